// Run folders (docs/design.md#run-folders): the names of their files, the overwrite guard, the
// resume config check and the guard that removes a failed command's empty folder.
#include "m2as/trainers/run/run_folder.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <filesystem>
#include <map>
#include <regex>

#include "m2as/core/error.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

constexpr std::array<std::pair<RunFile, const char*>, 13> kRunFiles{{
    {RunFile::kCheckpoint, "checkpoint.pt"},
    {RunFile::kPreviousCheckpoint, "checkpoint.previous.pt"},
    {RunFile::kDamagedCheckpoint, "checkpoint.damaged.pt"},
    {RunFile::kBestCheckpoint, "checkpoint.best.pt"},
    {RunFile::kMetrics, "metrics.csv"},
    {RunFile::kSummary, "summary.json"},
    {RunFile::kConfig, "config.yaml"},
    {RunFile::kProvenance, "run.json"},
    {RunFile::kPolicy, "policy.pt"},
    {RunFile::kLatentPlot, "latent.png"},
    {RunFile::kLossPlot, "loss.png"},
    {RunFile::kReturnPlot, "return.png"},
    {RunFile::kEvaluationPlot, "evaluation.png"},
}};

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

}  // namespace

const char* run_file_name(RunFile file) {
  for (const auto& [f, name] : kRunFiles)
    if (f == file) return name;
  throw Error("run folder: unknown run file");
}

std::string run_file(const std::string& out_dir, RunFile file) {
  return (fs::path(out_dir) / run_file_name(file)).string();
}

const std::vector<std::string>& run_file_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& entry : kRunFiles) n.emplace_back(entry.second);
    return n;
  }();
  return names;
}

void check_run_folder(const std::string& out_dir, const RunFolderOptions& options, const std::string& command) {
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
    throw Error(fmt::format("{}: --out {} is a file, not a folder", command, out_dir));
  // A run is what can be resumed: its checkpoint. The metrics of a run killed before its first
  // checkpoint hold nothing to continue from, and are replaced.
  const bool has_run = fs::exists(run_file(out_dir, RunFile::kCheckpoint), ec) ||
                       fs::exists(run_file(out_dir, RunFile::kPreviousCheckpoint), ec);
  if (options.resume()) {
    if (!has_run)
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

void make_folder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir, ec))
    throw Error(fmt::format("{}: cannot create the folder: {}", dir, ec ? ec.message() : "a file stands there"));
}

void make_run_folder(const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the run folder: {}", out_dir, ec.message()));
  // Temporaries of a writer that was killed (core/atomic_file.h names them .NAME.PID.N.tmp.EXT;
  // the previous checkpoint's link NAME.link.tmp, trainers/run/checkpoint_file.h) are never read;
  // they go, so they pile up nowhere.
  static const std::regex temporary(R"(^\..+\.[0-9]+\.[0-9]+\.tmp(\.[A-Za-z0-9]+)?$|\.link\.tmp$)");
  for (const auto& entry : fs::directory_iterator(out_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file(ec) && std::regex_search(name, temporary)) {
      fs::remove(entry.path(), ec);
      fmt::print(stderr, "m2as: removed the temporary file {} of an interrupted write\n", entry.path().string());
    }
  }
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
