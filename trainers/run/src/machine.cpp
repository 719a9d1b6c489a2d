// `m2as doctor` (docs/design.md#numerics): the LibTorch version, thread count, the BLAS library really mapped
// into this process (Debian's libblas.so.3 alternatives symlink decides it at load time) and a
// measured float32 GEMM rate, with a warning when the BLAS is not OpenBLAS-OpenMP.
#include "m2as/trainers/run/machine.h"

#include "m2as/core/error.h"
#include "m2as/trainers/run/process_group.h"
#include "m2as/trainers/run/progress.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <ATen/Version.h>
#include <dlfcn.h>
#include <fmt/format.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <vector>

namespace m2as::trainers {

namespace {

namespace fs = std::filesystem;

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// The headers' TORCH_VERSION, overridden by what the loaded library says about itself: its
// build settings (TORCH_VERSION=...) and, more precisely, its source folder (Debian's 1.13.1
// package keeps "1.13.0" in version.h but is built in .../pytorch-1.13.1+dfsg).
std::string detect_torch_version() {
  std::string version = TORCH_VERSION;
  const std::string config = at::show_config();
  std::smatch m;
  if (std::regex_search(config, m, std::regex(R"(TORCH_VERSION=([0-9][0-9A-Za-z.+]*))"))) version = m[1];
  if (std::regex_search(config, m, std::regex(R"(/pytorch-([0-9]+\.[0-9]+\.[0-9]+))"))) version = m[1];
  return version;
}

// Shared objects mapped into this process whose file name contains "blas", in map order.
std::vector<std::string> mapped_blas_libraries() {
  std::vector<std::string> found;
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    std::istringstream fields(line);
    std::string address, perms, offset, dev, inode, path;
    if (!(fields >> address >> perms >> offset >> dev >> inode)) continue;
    std::getline(fields, path);
    path.erase(0, path.find_first_not_of(' '));
    if (path.empty() || path[0] != '/') continue;
    const std::string name = lower(fs::path(path).filename().string());
    if (!contains(name, "blas") || !contains(name, ".so")) continue;
    std::error_code ec;
    const fs::path real = fs::canonical(path, ec);
    const std::string resolved = ec ? path : real.string();
    if (std::find(found.begin(), found.end(), resolved) == found.end()) found.push_back(resolved);
  }
  return found;
}

// LibTorch calls sgemm_ from libblas.so.3 (its NEEDED entry); OpenBLAS's own libopenblas.so.0
// is also mapped when liblapack.so.3 is OpenBLAS's, even with the reference libblas.
std::string primary_blas(const std::vector<std::string>& libraries) {
  for (const auto& p : libraries)
    if (lower(fs::path(p).filename().string()).rfind("libblas.so", 0) == 0) return p;
  for (const auto& p : libraries)
    if (contains(lower(p), "openblas")) return p;
  return libraries.empty() ? "" : libraries.front();
}

// openblas_get_parallel() of the given library or its dependencies: 0 sequential, 1 pthread,
// 2 OpenMP, -1 when it is not OpenBLAS.
int openblas_parallel(const std::string& path) {
  void* handle = dlopen(path.c_str(), RTLD_LAZY | RTLD_NOLOAD);
  if (!handle) return -1;
  int result = -1;
  if (void* fn = dlsym(handle, "openblas_get_parallel")) result = reinterpret_cast<int (*)()>(fn)();
  dlclose(handle);
  return result;
}

std::string classify(const std::string& path) {
  if (path.empty()) return "unknown";
  const std::string p = lower(path);
  if (contains(p, "openblas-openmp")) return "openblas-openmp";
  if (contains(p, "openblas-pthread")) return "openblas-pthread";
  const int parallel = openblas_parallel(path);
  if (parallel == 2) return "openblas-openmp";
  if (parallel == 1) return "openblas-pthread";
  if (parallel >= 0 || contains(p, "openblas")) return "unknown";  // e.g. sequential OpenBLAS
  if (contains(p, "/blas/")) return "reference";
  const bool other = contains(p, "blis") || contains(p, "atlas") || contains(p, "mkl");
  if (!other && fs::path(p).filename().string().rfind("libblas.so", 0) == 0) return "reference";
  return "unknown";
}

// Best float32 1024^3 torch::mm rate over a few runs, after a warm-up.
double measure_gemm_gflops() {
  torch::NoGradGuard no_grad;
  constexpr int64_t n = 1024;
  const auto gen = at::detail::createCPUGenerator(1234);
  const auto a = torch::rand({n, n}, gen, torch::kFloat32);
  const auto b = torch::rand({n, n}, gen, torch::kFloat32);
  auto seconds_of_mm = [&](at::Tensor& out) {
    const auto start = std::chrono::steady_clock::now();
    torch::mm_out(out, a, b);
    return seconds_since(start);
  };
  auto c = torch::empty({n, n}, torch::kFloat32);
  const double warm_up = seconds_of_mm(c);  // loads the BLAS, starts its threads
  // A slow BLAS (the reference one takes ~0.5 s per product): one more run tells enough.
  const int reps = warm_up > 0.25 ? 1 : 5;
  double best = warm_up;
  for (int rep = 0; rep < reps; ++rep) best = std::min(best, seconds_of_mm(c));
  return 2.0 * static_cast<double>(n * n * n) / std::max(best, 1e-9) / 1e9;
}

}  // namespace

std::pair<std::string, std::string> blas_in_use() {
  const std::string library = primary_blas(mapped_blas_libraries());
  return {library, classify(library)};
}

std::string torch_version_in_use() { return detect_torch_version(); }

DoctorReport run_doctor() {
  DoctorReport r;
  r.torch_version = detect_torch_version();
  r.threads = at::get_num_threads();
  r.gemm_gflops = measure_gemm_gflops();  // first, so the BLAS is surely loaded
  r.blas_library = primary_blas(mapped_blas_libraries());
  r.blas_kind = classify(r.blas_library);
  r.slow_blas = r.blas_kind != "openblas-openmp";
  r.gloo = gloo_available(&r.gloo_detail);
  try {
    r.launch = LaunchInfo::from_environment().describe();
  } catch (const Error& e) {
    r.launch = std::string("cannot join: ") + e.what();
  }
  return r;
}

std::string format_doctor(const DoctorReport& report) {
  std::string out;
  out += fmt::format("libtorch {}\n", report.torch_version);
  out += fmt::format("threads {} (torch::set_num_threads / --threads)\n", report.threads);
  if (report.blas_library.empty())
    out += fmt::format("blas none mapped into the process ({})\n", report.blas_kind);
  else
    out += fmt::format("blas {} ({})\n", report.blas_library, report.blas_kind);
  out += fmt::format("gemm {:.1f} GFLOP/s (float32 1024^3, {} thread{})\n", report.gemm_gflops, report.threads,
                     report.threads == 1 ? "" : "s");
  out += fmt::format("distributed {}: {}\n", report.gloo ? "yes" : "no", report.gloo_detail);
  out += fmt::format("launch {}\n", report.launch);
  if (report.slow_blas) {
    const char* install =
        "install libopenblas0-openmp (apt-get install libopenblas0-openmp; scripts/setup.sh "
        "does it)";
    if (report.blas_kind == "openblas-pthread")
      out += fmt::format(
          "WARNING: the pthread build of OpenBLAS ignores torch::set_num_threads "
          "and oversubscribes the cores: {}\n",
          install);
    else if (report.blas_kind == "reference")
      out += fmt::format(
          "WARNING: LibTorch runs on the reference BLAS: {} — GEMMs run ~20x "
          "slower with the reference BLAS\n",
          install);
    else
      out += fmt::format(
          "WARNING: not OpenBLAS-OpenMP: {} — GEMMs run ~20x slower with the "
          "reference BLAS\n",
          install);
    out +=
        "         if it is installed but not selected: update-alternatives --config "
        "libblas.so.3-x86_64-linux-gnu\n";
  }
  return out;
}

}  // namespace m2as::trainers
