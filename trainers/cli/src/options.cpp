// The shared option kinds of the `m2as` commands (docs/design.md#interfaces).
#include "m2as/trainers/cli/options.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

namespace m2as::trainers::cli {

CLI::Validator whole_number(int64_t lo, int64_t hi) {
  const bool unbounded = hi == std::numeric_limits<int64_t>::max();
  const std::string range = unbounded ? fmt::format(">= {}", lo) : fmt::format("from {} to {}", lo, hi);
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        size_t used = 0;
        long long v = 0;
        try {
          v = std::stoll(s, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != s.size()) return fmt::format("expected a whole number {}, got '{}'", range, s);
        if (v < lo || v > hi) return fmt::format("expected a whole number {}, got {}", range, s);
        return std::string();
      },
      unbounded ? fmt::format("[{}, inf)", lo) : fmt::format("[{}, {}]", lo, hi));
}

CLI::Validator real_number(double lo, double hi, bool open_low) {
  const std::string range = open_low ? fmt::format("> {} and <= {}", lo, hi) : fmt::format("from {} to {}", lo, hi);
  return CLI::Validator(
      [lo, hi, open_low, range](std::string& s) -> std::string {
        size_t used = 0;
        double v = 0;
        try {
          v = std::stod(s, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != s.size() || !std::isfinite(v))
          return fmt::format("expected a number {}, got '{}'", range, s);
        if ((open_low ? v <= lo : v < lo) || v > hi) return fmt::format("expected a number {}, got {}", range, s);
        return std::string();
      },
      fmt::format("{}{}, {}]", open_low ? "(" : "[", lo, hi));
}

CLI::Validator thread_count() { return whole_number(1, 256); }

Config load_config(const std::string& path, const std::vector<std::string>& sets, const std::optional<int64_t>& seed,
                   const std::optional<int>& threads) {
  Config c = Config::load(path, sets);
  if (seed) c.apply_override(fmt::format("seed={}", *seed));
  if (threads) c.apply_override(fmt::format("threads={}", *threads));
  return c;
}

Config RunCommandOptions::load() const { return load_config(config, sets, seed, threads); }

RunFolderOptions RunCommandOptions::folder() const {
  return RunFolderOptions().resume(resume).force(force).inputs({{"config", config}});
}

void add_run_options(CLI::App& app, RunCommandOptions& o, const std::string& config_help,
                     const std::string& set_example, const std::string& resume_help,
                     const std::function<void(CLI::App&)>& after_config) {
  app.add_option("--config", o.config, config_help)->required()->check(CLI::ExistingFile);
  if (after_config) after_config(app);
  app.add_option("--out", o.out, "run folder")->required();
  app.add_option("--set", o.sets, "override a config key: " + set_example);
  app.add_option("--seed", o.seed, "seed (default: the config's)")->check(whole_number(0));
  app.add_option("--threads", o.threads, "LibTorch threads (default: the config's)")->check(thread_count());
  auto* resume = app.add_flag("--resume", o.resume, resume_help);
  app.add_flag("--force", o.force, "start over in a folder that holds a run (its run files are replaced)")
      ->excludes(resume);
}

std::string parent_folder(const std::string& file) { return std::filesystem::path(file).parent_path().string(); }

}  // namespace m2as::trainers::cli
