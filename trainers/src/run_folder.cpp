// Run folders (docs/design.md#run-folders): the overwrite guard, the resume config check,
// provenance (run.json) and the guard that removes a failed command's empty folder.
#include "m2as/trainers/run_folder.h"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <torch/torch.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/core/version.h"
#include "m2as/trainers/doctor.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

std::vector<std::string>& stored_command_line() {
  static std::vector<std::string> args;
  return args;
}

// Every leaf of a YAML tree as key path -> its value in YAML flow form.
void flatten(const YAML::Node& node, const std::string& prefix, std::map<std::string, std::string>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      flatten(kv.second, prefix.empty() ? key : prefix + "." + key, out);
    }
    return;
  }
  YAML::Emitter e;
  e.SetMapFormat(YAML::Flow);
  e.SetSeqFormat(YAML::Flow);
  e << node;
  out[prefix] = e.c_str();
}

bool is_allowed(const std::string& key, const std::vector<std::string>& allowed) {
  for (const auto& a : allowed) {
    if (key == a) return true;
    if (!a.empty() && a.back() == '.' && key.rfind(a, 0) == 0) return true;
  }
  return false;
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

}  // namespace

const std::vector<std::string>& run_file_names() {
  static const std::vector<std::string> names{"checkpoint.pt",
                                              "checkpoint.previous.pt",
                                              "checkpoint.damaged.pt",
                                              "checkpoint.best.pt",
                                              "metrics.csv",
                                              "summary.json",
                                              "config.yaml",
                                              "run.json",
                                              "policy.pt",
                                              "latent.png",
                                              "loss.png",
                                              "return.png",
                                              "evaluation.png"};
  return names;
}

void check_run_folder(const std::string& out_dir, const RunFolderOptions& options, const std::string& command) {
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
    throw Error(fmt::format("{}: --out {} is a file, not a folder", command, out_dir));
  const fs::path dir(out_dir);
  // A run is what can be resumed: its checkpoint. The metrics of a run killed before its first
  // checkpoint hold nothing to continue from, and are replaced.
  const bool has_run = fs::exists(dir / "checkpoint.pt", ec) || fs::exists(dir / "checkpoint.previous.pt", ec);
  if (options.resume()) {
    if (!fs::exists(dir / "checkpoint.pt", ec) && !fs::exists(dir / "checkpoint.previous.pt", ec))
      throw Error(fmt::format("{}: --resume: {} holds no checkpoint.pt to continue from", command, out_dir));
    return;
  }
  if (has_run && !options.force())
    throw Error(
        fmt::format("{}: {} already holds a run (its checkpoint.pt); --resume continues it, --force starts over "
                    "and replaces its files, or choose another --out",
                    command, out_dir));
}

void clear_run_folder(const std::string& out_dir, const std::vector<RunInput>& inputs) {
  std::error_code ec;
  for (const auto& in : inputs) {
    if (in.path.empty() || !fs::exists(in.path, ec)) continue;
    for (const auto& name : run_file_names())
      if (fs::exists(fs::path(out_dir) / name, ec) && fs::equivalent(in.path, fs::path(out_dir) / name, ec))
        throw Error(fmt::format("--force would remove {}, which this command reads ({}); give the run another --out",
                                in.path, in.role));
  }
  int removed = 0;
  for (const auto& name : run_file_names()) {
    const fs::path p = fs::path(out_dir) / name;
    if (fs::is_regular_file(p, ec) && fs::remove(p, ec)) ++removed;
  }
  if (removed > 0) fmt::print(stderr, "m2as: --force: removed the {} file(s) of the run in {}\n", removed, out_dir);
}

std::vector<std::string> config_changes(const std::string& old_yaml, const std::string& new_yaml,
                                        const std::vector<std::string>& allowed) {
  std::map<std::string, std::string> a, b;
  flatten(YAML::Load(old_yaml), "", a);
  flatten(YAML::Load(new_yaml), "", b);
  std::map<std::string, std::pair<std::string, std::string>> all;
  for (const auto& [k, v] : a) all[k] = {v, "(absent)"};
  for (const auto& [k, v] : b) {
    auto it = all.find(k);
    if (it == all.end())
      all[k] = {"(absent)", v};
    else
      it->second.second = v;
  }
  std::vector<std::string> out;
  for (const auto& [k, v] : all)
    if (v.first != v.second && !is_allowed(k, allowed))
      out.push_back(fmt::format("{}: {} -> {}", k, v.first, v.second));
  return out;
}

void check_resume_config(const std::string& checkpoint, const std::string& stored_yaml, const std::string& new_yaml,
                         const std::vector<std::string>& allowed) {
  if (stored_yaml.empty()) return;  // checkpoints of before the config was stored
  const auto changes = config_changes(stored_yaml, new_yaml, allowed);
  if (changes.empty()) return;
  std::vector<std::string> keys;
  for (const auto& k : allowed) keys.push_back(!k.empty() && k.back() == '.' ? k + "*" : k);
  throw Error(fmt::format(
      "{}: --resume with a config that differs from the run's in {} key(s): {}; only {} may change on --resume; use "
      "the run's config (its config.yaml) or start a new run (--force, or another --out)",
      checkpoint, changes.size(), fmt::join(changes, "; "), fmt::join(keys, ", ")));
}

void set_command_line(int argc, const char* const* argv) {
  auto& args = stored_command_line();
  args.assign(argv, argv + argc);
}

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
  const std::string path = (fs::path(out_dir) / "run.json").string();
  // The sub-command of a record ("train", "evaluate"); "" for library calls.
  const auto subcommand = [](const nlohmann::json& r) {
    return r.is_object() && r.contains("command") && r["command"].is_array() && r["command"].size() > 1 &&
                   r["command"][1].is_string()
               ? r["command"][1].get<std::string>()
               : std::string();
  };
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

void check_output_file(const std::string& path, const std::string& option, bool create) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(fmt::format("{} {}: is a folder; give a file name in it", option, path));
  const fs::path parent = fs::absolute(path, ec).parent_path();
  for (fs::path p = parent; !p.empty(); p = p.parent_path()) {
    if (fs::exists(p, ec)) {
      if (!fs::is_directory(p, ec))
        throw Error(fmt::format("{} {}: {} is a file, so the file cannot be written there", option, path, p.string()));
      break;
    }
    if (p == p.root_path()) break;
  }
  if (create && !fs::is_directory(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec)
      throw Error(fmt::format("{} {}: cannot create its folder {}: {}", option, path, parent.string(), ec.message()));
  }
}

NewFolderGuard::NewFolderGuard(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  // Not normalised: "link/../new" is made under the link's target, as the kernel resolves it.
  for (fs::path p = fs::absolute(path, ec); !p.empty() && p != p.root_path(); p = p.parent_path()) {
    if (p.filename().empty()) continue;  // a trailing '/'
    if (fs::exists(p, ec)) break;
    created_.push_back(p.string());
  }
}

NewFolderGuard::~NewFolderGuard() {
  std::error_code ec;
  for (const auto& p : created_) {  // innermost first; stop at the first that is not an empty folder
    if (!fs::is_directory(p, ec) || !fs::is_empty(p, ec)) break;
    fs::remove(p, ec);
  }
}

}  // namespace m2as::trainers
