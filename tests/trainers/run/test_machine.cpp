// Tests of trainers/run/src/machine.cpp, `m2as doctor` (docs/design.md#numerics): what the process runs on, the
// kind of BLAS it reports for each of Debian's BLAS alternatives and the warning for a slow one,
// and the report's text.
#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include "m2as/trainers/run/machine.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

namespace {

/// This process's report, measured once (about a second).
const DoctorReport& doctor_report() {
  static const DoctorReport report = run_doctor();
  return report;
}

/// Debian's alternatives of libblas.so.3 (the folder that holds it), the kind `m2as doctor` must
/// report for each, and a part of its warning ("" for none).
struct BlasAlternative {
  std::string folder, kind, warning;
};

const std::vector<BlasAlternative>& blas_alternatives() {
  static const std::vector<BlasAlternative> a = {
      {"/usr/lib/x86_64-linux-gnu/openblas-openmp", "openblas-openmp", ""},
      {"/usr/lib/x86_64-linux-gnu/openblas-pthread", "openblas-pthread",
       "the pthread build of OpenBLAS ignores torch::set_num_threads"},
      {"/usr/lib/x86_64-linux-gnu/blas", "reference", "~20x slower with the reference BLAS"}};
  return a;
}

bool loader_is_redirected() { return std::getenv("LD_LIBRARY_PATH") || std::getenv("LD_PRELOAD"); }

}  // namespace

TEST(Doctor, ReportsWhatTheProcessRunsOn) {
  const DoctorReport& r = doctor_report();
  EXPECT_TRUE(std::regex_match(r.torch_version, std::regex(R"([0-9]+\.[0-9]+\.[0-9]+.*)"))) << r.torch_version;
  EXPECT_EQ(r.threads, at::get_num_threads());
  ASSERT_FALSE(r.blas_library.empty());
  EXPECT_TRUE(fs::exists(r.blas_library)) << r.blas_library;
  EXPECT_EQ(fs::path(r.blas_library), fs::canonical(r.blas_library));  // the real path
  EXPECT_GT(r.gemm_gflops, 0.0);
  EXPECT_LT(r.gemm_gflops, 1e5);
  // Debian's LibTorch has c10d with Gloo; the test process was not launched as a rank.
  EXPECT_TRUE(r.gloo) << r.gloo_detail;
  const auto text = format_doctor(r);
  EXPECT_NE(text.find("distributed yes: c10d with the Gloo backend"), std::string::npos) << text;
  EXPECT_NE(text.find("launch single process"), std::string::npos) << text;
  // Debian's libblas.so.3 alternatives link decides what LibTorch loads.
  const fs::path system_blas = "/usr/lib/x86_64-linux-gnu/libblas.so.3";
  if (fs::exists(system_blas) && !loader_is_redirected()) {
    EXPECT_EQ(r.blas_library, fs::canonical(system_blas).string());
  }
}

// The kind of the BLAS this process loaded: the one its alternative stands for, in the report
// and in its text, with a warning exactly when it is not OpenBLAS-OpenMP.
TEST(Doctor, TheLoadedAlternativeGivesItsKindAndAWarningUnlessOpenMP) {
  const DoctorReport& r = doctor_report();
  const std::string text = format_doctor(r);
  EXPECT_NE(text.find("blas " + r.blas_library + " (" + r.blas_kind + ")\n"), std::string::npos) << text;
  EXPECT_EQ(r.slow_blas, r.blas_kind != "openblas-openmp");
  EXPECT_EQ(text.find("WARNING") != std::string::npos, r.slow_blas) << text;
  const fs::path system_blas = "/usr/lib/x86_64-linux-gnu/libblas.so.3";
  if (!fs::exists(system_blas) || loader_is_redirected()) GTEST_SKIP() << "not Debian's libblas.so.3 alternatives";
  const std::string folder = fs::canonical(system_blas).parent_path().string();
  for (const auto& a : blas_alternatives()) {
    if (a.folder != folder) continue;
    EXPECT_EQ(r.blas_kind, a.kind) << r.blas_library;
    if (!a.warning.empty()) EXPECT_NE(text.find(a.warning), std::string::npos) << text;
    return;
  }
  ADD_FAILURE() << "libblas.so.3 is " << fs::canonical(system_blas) << ", none of the alternatives this test knows";
}

// Every other installed alternative, loaded in front of the selected one (LD_LIBRARY_PATH), is
// named with its kind by `m2as doctor`, which warns for all but OpenBLAS-OpenMP. (The selected
// one is this process's: the test above.)
TEST(Doctor, NamesTheKindOfEveryInstalledAlternative) {
  if (loader_is_redirected()) GTEST_SKIP() << "LD_LIBRARY_PATH or LD_PRELOAD is set";
  const auto dir = fresh_dir("doctor");
  const std::string loaded = fs::path(doctor_report().blas_library).parent_path().string();
  int others = 0;
  for (const auto& a : blas_alternatives()) {
    const fs::path library = fs::path(a.folder) / "libblas.so.3";
    if (!fs::exists(library) || a.folder == loaded) continue;
    ++others;
    const auto log = dir / "doctor.txt";
    const std::string cmd =
        "LD_LIBRARY_PATH=" + a.folder + " " + M2AS_CLI + " doctor --threads 1 > " + log.string() + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << read_text(log);
    const std::string text = read_text(log);
    EXPECT_NE(text.find("blas " + fs::canonical(library).string() + " (" + a.kind + ")\n"), std::string::npos)
        << a.folder << "\n"
        << text;
    if (a.warning.empty()) {
      EXPECT_EQ(text.find("WARNING"), std::string::npos) << a.folder << "\n" << text;
    } else {
      EXPECT_NE(text.find("WARNING: "), std::string::npos) << a.folder << "\n" << text;
      EXPECT_NE(text.find(a.warning), std::string::npos) << a.folder << "\n" << text;
    }
  }
  fs::remove_all(dir);
  if (others == 0) GTEST_SKIP() << "no BLAS alternative is installed besides " << loaded;
}

TEST(Doctor, FormatShowsLinesAndWarnsOnSlowBlas) {
  DoctorReport r;
  r.torch_version = "1.13.1";
  r.threads = 2;
  r.blas_library = "/usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3";
  r.blas_kind = "openblas-openmp";
  r.gemm_gflops = 95.34;
  r.gloo = true;
  r.gloo_detail = "c10d with the Gloo backend (TCP transport)";
  r.launch = "rank 1 of 2 (local rank 1), store 127.0.0.1:29500 served by rank 0, launched by torchrun";
  EXPECT_EQ(format_doctor(r),
            "libtorch 1.13.1\n"
            "threads 2 (torch::set_num_threads / --threads)\n"
            "blas /usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3 (openblas-openmp)\n"
            "gemm 95.3 GFLOP/s (float32 1024^3, 2 threads)\n"
            "distributed yes: c10d with the Gloo backend (TCP transport)\n"
            "launch rank 1 of 2 (local rank 1), store 127.0.0.1:29500 served by rank 0, launched by torchrun\n");
  r.blas_library = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3";
  r.blas_kind = "reference";
  r.gemm_gflops = 4.9;
  r.threads = 1;
  r.slow_blas = true;
  const std::string text = format_doctor(r);
  EXPECT_NE(text.find("gemm 4.9 GFLOP/s (float32 1024^3, 1 thread)\n"), std::string::npos);
  EXPECT_NE(text.find("WARNING: "), std::string::npos) << text;
  EXPECT_NE(text.find("apt-get install libopenblas0-openmp; scripts/setup.sh does it"), std::string::npos) << text;
  EXPECT_NE(text.find("~20x slower with the reference BLAS"), std::string::npos) << text;
  // No BLAS mapped at all: said so, of unknown kind, with the warning.
  r.blas_library = "";
  r.blas_kind = "unknown";
  const std::string none = format_doctor(r);
  EXPECT_NE(none.find("blas none mapped into the process (unknown)\n"), std::string::npos) << none;
  EXPECT_NE(none.find("WARNING: not OpenBLAS-OpenMP"), std::string::npos) << none;
}
