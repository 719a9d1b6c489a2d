// run.json (docs/design.md#run-folders): what produced a run folder, its inputs' SHA-256 (OpenSSL).
#include "m2as/trainers/run/provenance.h"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/core/version.h"
#include "m2as/trainers/run/machine.h"
#include "m2as/trainers/run/run_folder.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

std::vector<std::string>& stored_command_line() {
  static std::vector<std::string> args;
  return args;
}

std::string hex_digest(const unsigned char* digest, unsigned int size) {
  std::string hex;
  for (unsigned int i = 0; i < size; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// The sub-command of a record ("train", "evaluate"); "" for library calls.
std::string subcommand(const nlohmann::json& r) {
  return r.is_object() && r.contains("command") && r["command"].is_array() && r["command"].size() > 1 &&
                 r["command"][1].is_string()
             ? r["command"][1].get<std::string>()
             : std::string();
}

}  // namespace

void set_command_line(int argc, const char* const* argv) { stored_command_line().assign(argv, argv + argc); }

const std::vector<std::string>& command_line() { return stored_command_line(); }

std::string sha256_hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &size, EVP_sha256(), nullptr) != 1)
    throw Error("SHA-256: OpenSSL's EVP_Digest failed");
  return hex_digest(digest, size);
}

std::string sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot read the file to record its checksum", path));
  // Streamed in blocks: data sets can be hundreds of megabytes.
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw Error("SHA-256: OpenSSL failed");
  std::vector<char> block(1 << 20);
  while (in) {
    in.read(block.data(), static_cast<std::streamsize>(block.size()));
    if (in.gcount() > 0 && EVP_DigestUpdate(ctx.get(), block.data(), static_cast<size_t>(in.gcount())) != 1)
      throw Error("SHA-256: OpenSSL failed");
  }
  if (in.bad()) throw Error(fmt::format("{}: reading the file to record its checksum failed", path));
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_DigestFinal_ex(ctx.get(), digest, &size) != 1) throw Error("SHA-256: OpenSSL failed");
  return hex_digest(digest, size);
}

nlohmann::json run_provenance(const std::vector<RunInput>& inputs, int threads) {
  nlohmann::json j;
  j["m2as"] = {{"version", m2as::version()}, {"commit", m2as::git_commit()}};
  j["command"] = command_line();
  std::error_code ec;
  j["cwd"] = fs::current_path(ec).string();
  char host[256] = {0};
  j["host"] = gethostname(host, sizeof host - 1) == 0 ? std::string(host) : std::string();
  j["started"] = utc_now();
  j["libtorch"] = torch_version_in_use();
  j["threads"] = threads;
  j["hardware_threads"] = std::thread::hardware_concurrency();
  const auto [library, kind] = blas_in_use();
  j["blas"] = {{"library", library}, {"kind", kind}};
  j["inputs"] = nlohmann::json::array();
  for (const auto& in : inputs) {
    if (in.path.empty()) continue;
    nlohmann::json e{{"role", in.role}, {"path", in.path}};
    const auto canonical = fs::weakly_canonical(in.path, ec);
    if (!ec) e["absolute_path"] = canonical.string();
    e["bytes"] = fs::file_size(in.path, ec);
    e["sha256"] = sha256_file(in.path);
    j["inputs"].push_back(e);
  }
  return j;
}

void write_run_provenance(const std::string& out_dir, const std::vector<RunInput>& inputs, int threads, bool resumed) {
  write_run_provenance(out_dir, run_provenance(inputs, threads), resumed);
}

void write_run_provenance(const std::string& out_dir, const nlohmann::json& record, bool resumed) {
  const std::string path = run_file(out_dir, RunFile::kProvenance);
  nlohmann::json out = record;
  std::error_code ec;
  if (fs::exists(path, ec)) {
    try {
      std::ifstream in(path);
      nlohmann::json first = nlohmann::json::parse(in);
      const char* list = resumed ? "resumes" : subcommand(first) != subcommand(record) ? "later" : nullptr;
      if (first.is_object() && list) {
        if (!first.contains(list) || !first[list].is_array()) first[list] = nlohmann::json::array();
        first[list].push_back(record);
        out = first;
      }
    } catch (const nlohmann::json::exception& e) {
      fmt::print(stderr, "m2as: {} does not read as JSON ({}); writing a new one\n", path, e.what());
    }
  }
  write_file_atomic(path, out.dump(2) + "\n");
}

}  // namespace m2as::trainers
