// The `m2as` command: sub-commands for every stage of the pipeline (docs/design.md#interfaces). The only place
// that turns exceptions into messages and exit codes.
#include <fmt/format.h>
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/core/memory.h"
#include "m2as/core/version.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/doctor.h"
#include "m2as/trainers/evaluate.h"
#include "m2as/trainers/experiment.h"
#include "m2as/trainers/export.h"
#include "m2as/trainers/export_policy.h"
#include "m2as/trainers/generate_data.h"
#include "m2as/trainers/pretrain.h"
#include "m2as/trainers/render_episode.h"
#include "m2as/trainers/rl_config.h"
#include "m2as/trainers/run_folder.h"
#include "m2as/trainers/train.h"

using namespace m2as;
using namespace m2as::trainers;

namespace {

// Exit status of every command (README, "Exit status").
constexpr int kExitRunError = 1;    // a file, a key or a value found wrong while running
constexpr int kExitUsageError = 2;  // the command line itself

const char* const kExitCodesText =
    "Exit status: 0 done; 1 a run error (a file, a config key or a value found wrong: the message names it, nothing "
    "good is overwritten); 2 a usage error (the command line); 128+N stopped by signal N after writing a checkpoint "
    "(130 Ctrl-C, 143 SIGTERM: run the same command with --resume, not --force).";

// Loads a config file and applies --set / --seed / --threads overrides (in that order).
Config load_config(const std::string& path, const std::vector<std::string>& sets, const std::optional<int64_t>& seed,
                   const std::optional<int>& threads) {
  Config c = Config::load(path, sets);
  if (seed) c.apply_override(fmt::format("seed={}", *seed));
  if (threads) c.apply_override(fmt::format("threads={}", *threads));
  return c;
}

// A whole number in [lo, hi], with a message that says so in words (CLI11's own prints the
// limits of the type, 300 digits for a double).
CLI::Validator whole_number(int64_t lo, int64_t hi = std::numeric_limits<int64_t>::max()) {
  const std::string range =
      hi == std::numeric_limits<int64_t>::max() ? fmt::format(">= {}", lo) : fmt::format("from {} to {}", lo, hi);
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
      hi == std::numeric_limits<int64_t>::max() ? fmt::format("[{}, inf)", lo) : fmt::format("[{}, {}]", lo, hi));
}

// A number in (lo, hi] (open below when `open_low`), in words.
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

// Edit distance, for "did you mean".
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The sub-command of `app` nearest to `word`, when it is near enough to be a typo.
std::optional<std::string> nearest_subcommand(const CLI::App& app, const std::string& word) {
  std::optional<std::string> best;
  size_t best_distance = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    const size_t d = edit_distance(word, sub->get_name());
    const bool prefix = sub->get_name().rfind(word, 0) == 0 && word.size() >= 2;
    if (prefix || d < best_distance) {
      best = sub->get_name();
      best_distance = prefix ? 0 : d;
    }
  }
  return best;
}

// A word where a sub-command is expected that names none: a one-line usage error with the nearest.
std::optional<std::string> unknown_subcommand(const CLI::App& app, int argc, char** argv) {
  const CLI::App* level = &app;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return std::nullopt;  // options: CLI11 judges them
    const auto subs = level->get_subcommands([](const CLI::App*) { return true; });
    if (subs.empty()) return std::nullopt;
    const auto it = std::find_if(subs.begin(), subs.end(), [&](const CLI::App* s) { return s->get_name() == word; });
    if (it != subs.end()) {
      level = *it;
      continue;
    }
    std::vector<std::string> names;
    for (const auto* s : subs) names.push_back(s->get_name());
    const auto near = nearest_subcommand(*level, word);
    const std::string where = level == &app ? "m2as" : "m2as " + level->get_name();
    return fmt::format("unknown command '{}'{} ({} has: {})", word,
                       near ? fmt::format("; did you mean '{} {}'?", where, *near) : std::string(), where,
                       fmt::join(names, ", "));
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  m2as::keep_freed_memory();           // tensors of a step are reused, not faulted in again (core/memory.h)
  m2as::install_interrupt_handlers();  // SIGINT / SIGTERM: checkpoint and stop (core/interrupt.h)
  set_command_line(argc, argv);        // recorded in every run folder's run.json (trainers/run_folder.h)
  CLI::App app{"m2as: learning active sensing with a perceived environment (M2VAE + multi-headed DQN)"};
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();
  app.set_version_flag(
      "--version", fmt::format("m2as {} (commit {}), LibTorch {}", m2as::version(), m2as::git_commit(), TORCH_VERSION));
  app.footer(kExitCodesText);
  const auto threads_check = whole_number(1, 256);

  auto* doctor = app.add_subcommand("doctor", "LibTorch version, threads and the BLAS really in use");
  std::optional<int> doctor_threads;
  doctor->add_option("--threads", doctor_threads, "threads to measure with (default: LibTorch's)")
      ->check(threads_check);

  auto* gen = app.add_subcommand("generate-data", "write a data set as DIR/train.pt and DIR/test.pt");
  std::string gen_dataset = "mog", gen_out, gen_cache = ".cache/mnist-fashion";
  int64_t gen_samples = 60000, gen_seed = 1;
  double gen_test_fraction = 0.01;
  std::optional<int> gen_threads;
  gen->add_option("--dataset", gen_dataset, "mog | mnist-fashion")->check(CLI::IsMember({"mog", "mnist-fashion"}));
  gen->add_option("--out", gen_out, "output folder")->required();
  gen->add_option("--samples", gen_samples, "samples (mog; env: overrides data.samples)")
      ->check(whole_number(10, 100000000));
  gen->add_option("--test-fraction", gen_test_fraction, "fraction in test.pt")->check(real_number(1e-4, 0.5, false));
  gen->add_option("--seed", gen_seed, "seed")->check(whole_number(0));
  gen->add_option("--threads", gen_threads, "LibTorch threads (default: LibTorch's)")->check(threads_check);
  gen->add_option("--cache", gen_cache, "mnist-fashion cache (scripts/get_mnist_fashion.sh)");
  std::string gen_config;
  std::vector<std::string> gen_sets;
  gen->add_option("--config", gen_config,
                  "the env data set from a YAML config (configs/env.yaml; world and data "
                  "sections); --samples, --seed, --test-fraction override data.*")
      ->check(CLI::ExistingFile);
  gen->add_option("--set", gen_sets, "override a config key (with --config): --set world.objects.count=6");

  auto* rw =
      app.add_subcommand("render-world", "draw a world of a config (map, objects, robots, sensor rays, paths) as PNG");
  std::string rw_config, rw_out;
  std::vector<std::string> rw_sets;
  int64_t rw_seed = 1;
  int rw_width = 1000;
  rw->add_option("--config", rw_config, "YAML config with a world section (configs/env.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  rw->add_option("--out", rw_out, "output PNG")->required();
  rw->add_option("--seed", rw_seed, "the world's seed")->check(whole_number(0));
  rw->add_option("--set", rw_sets, "override a config key: --set world.map=maps/turtlebot3_world.yaml");
  rw->add_option("--width", rw_width, "image width in pixels")->check(whole_number(200, 20000));

  auto* pre = app.add_subcommand("pretrain", "train the M2VAE (docs/design.md#m2vae) into a run folder");
  std::string pre_config, pre_out;
  std::vector<std::string> pre_sets;
  std::optional<int64_t> pre_seed;
  std::optional<int> pre_threads;
  bool pre_resume = false, pre_force = false;
  pre->add_option("--config", pre_config, "YAML config (configs/mog.yaml)")->required()->check(CLI::ExistingFile);
  pre->add_option("--out", pre_out, "run folder")->required();
  pre->add_option("--set", pre_sets, "override a config key: --set train.epochs=5");
  pre->add_option("--seed", pre_seed, "seed (default: the config's)")->check(whole_number(0));
  pre->add_option("--threads", pre_threads, "LibTorch threads (default: the config's)")->check(threads_check);
  auto* pre_resume_flag = pre->add_flag("--resume", pre_resume, "continue from OUT/checkpoint.pt");
  pre->add_flag("--force", pre_force, "start over in a folder that holds a run (its run files are replaced)")
      ->excludes(pre_resume_flag);

  auto* exp = app.add_subcommand("export", "TorchScript exports");
  exp->require_subcommand(1);
  auto* exp_vae = exp->add_subcommand("vae", "export a pretrained M2VAE checkpoint");
  std::string exp_ckpt, exp_out;
  exp_vae->add_option("--checkpoint", exp_ckpt, "checkpoint.pt of `m2as pretrain`")->required();
  exp_vae->add_option("--out", exp_out, "output .pt")->required();

  auto* exp_pol = exp->add_subcommand("policy", "export a trained multi-headed DQN (forward, act)");
  std::string pol_ckpt, pol_out;
  exp_pol->add_option("--checkpoint", pol_ckpt, "checkpoint.pt of `m2as train`")->required();
  exp_pol->add_option("--out", pol_out, "output .pt")->required();

  auto* tr = app.add_subcommand(
      "train", "train the multi-headed DQN on the perceived environment (docs/design.md#perceived-environment, #dqn)");
  std::string tr_config, tr_vae, tr_out;
  std::vector<std::string> tr_sets;
  std::optional<int64_t> tr_seed;
  std::optional<int> tr_threads;
  bool tr_resume = false, tr_force = false;
  tr->add_option("--config", tr_config, "YAML config (configs/active_sensing.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  tr->add_option(
      "--vae", tr_vae,
      "REQUIRED unless --resume: checkpoint.pt of `m2as pretrain` on the env data set (runs/default/vae-env)");
  tr->add_option("--out", tr_out, "run folder")->required();
  tr->add_option("--set", tr_sets, "override a config key: --set train.rounds=50");
  tr->add_option("--seed", tr_seed, "seed (default: the config's)")->check(whole_number(0));
  tr->add_option("--threads", tr_threads, "LibTorch threads (default: the config's)")->check(threads_check);
  auto* tr_resume_flag = tr->add_flag("--resume", tr_resume, "continue from OUT/checkpoint.pt (its M2VAE)");
  tr->add_flag("--force", tr_force, "start over in a folder that holds a run (its run files are replaced)")
      ->excludes(tr_resume_flag);

  auto* ev = app.add_subcommand("evaluate", "compare the learnt policy with the baselines (docs/design.md#evaluation)");
  std::string ev_ckpt, ev_out, ev_policies = fmt::format("{}", fmt::join(agents::policy_names(), ",")), ev_decisions;
  std::optional<int64_t> ev_episodes, ev_seed;
  std::optional<int> ev_threads;
  ev->add_option("--checkpoint", ev_ckpt, "checkpoint.pt (or checkpoint.best.pt) of `m2as train`")->required();
  ev->add_option("--policies", ev_policies, "comma-separated, of: " + agents::policy_names_text());
  ev->add_option("--episodes", ev_episodes, "episodes per policy (default: the run's evaluate.episodes)")
      ->check(whole_number(1, 1000000));
  ev->add_option("--seed", ev_seed, "seed of the first episode (default: the run's evaluate.seed, 1000000000)")
      ->check(whole_number(0));
  ev->add_option("--threads", ev_threads, "LibTorch threads (default: the run's)")->check(threads_check);
  ev->add_option("--out", ev_out, "folder for evaluation.json, evaluation.md and evaluation_episodes.csv")->required();
  ev->add_option("--decisions-out", ev_decisions, "also write every DQN decision (stored data form) to this .pt");
  std::vector<std::string> ev_sets;
  ev->add_option("--set", ev_sets,
                 "override a world.*, env.* or evaluate.* key of the run: --set world.map=maps/office.yaml");

  auto* ex = app.add_subcommand("experiment",
                                "train and evaluate a grid of settings x seeds, then report over seeds (README)");
  std::string ex_config, ex_out;
  bool ex_report_only = false;
  ex->add_option("--config", ex_config, "experiment file, e.g. experiments/learnt_team.yaml")->required();
  ex->add_option("--out", ex_out, "folder of the runs and the report (finished runs are skipped)")->required();
  ex->add_flag("--report-only", ex_report_only, "only write the report of the runs that have finished");
  std::vector<int64_t> ex_seeds;
  std::optional<int> ex_threads;
  ex->add_option("--seeds", ex_seeds, "training seeds, comma-separated (default: the experiment file's seeds)")
      ->delimiter(',')
      ->check(whole_number(0));
  ex->add_option("--threads", ex_threads, "LibTorch threads of every run (default: each setting's config)")
      ->check(threads_check);

  auto* re =
      app.add_subcommand("render-episode", "frames, episode.csv and a video of one greedy episode of a trained policy");
  std::string re_ckpt, re_out, re_policy = "dqn";
  int64_t re_seed = 1000000000;
  int re_width = 1000;
  double re_fps = 1.0;
  bool re_no_video = false;
  std::optional<int> re_threads;
  re->add_option("--checkpoint", re_ckpt, "checkpoint.pt of `m2as train`")->required();
  re->add_option("--seed", re_seed, "the episode's seed (evaluation seeds start at 1000000000)")
      ->check(whole_number(0));
  re->add_option("--out", re_out, "folder for frame_NNN.png, episode.csv and episode.avi")->required();
  re->add_option("--policy", re_policy, "who plays: " + agents::policy_names_text())
      ->check(CLI::IsMember(agents::policy_names()));
  re->add_option("--width", re_width, "frame width in pixels")->check(whole_number(200, 20000));
  re->add_option("--fps", re_fps, "frames per second of episode.avi")->check(real_number(0, 240, true));
  re->add_option("--threads", re_threads, "LibTorch threads (default: the run's)")->check(threads_check);
  re->add_flag("--no-video", re_no_video, "write only the frames and episode.csv");
  std::vector<std::string> re_sets;
  re->add_option("--set", re_sets,
                 "override a world.*, env.* or evaluate.* key of the run: --set world.map=maps/office.yaml");

  // Exit status: kExitCodesText.
  const auto usage_error = [](const std::string& what) {
    fmt::print(stderr, "m2as: {} (m2as --help lists the commands, m2as COMMAND --help their options)\n", what);
    return kExitUsageError;
  };
  if (const auto unknown = unknown_subcommand(app, argc, argv)) return usage_error(*unknown);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return usage_error(e.what());
  }
  if (*tr && !tr_resume && tr_vae.empty())
    return usage_error("train: --vae is required (the M2VAE of `m2as pretrain`), unless --resume continues a run");
  if (*gen && !gen_config.empty() && gen->count("--dataset"))
    return usage_error("generate-data: --config makes the env data set; drop --dataset");

  // The folder a command writes into: removed again when the command fails before writing in it.
  std::string out_folder;
  if (*gen) out_folder = gen_out;
  if (*pre) out_folder = pre_out;
  if (*tr) out_folder = tr_out;
  if (*ev) out_folder = ev_out;
  if (*ex) out_folder = ex_out;
  if (*re) out_folder = re_out;
  if (*rw) out_folder = std::filesystem::path(rw_out).parent_path().string();
  if (*exp_vae) out_folder = std::filesystem::path(exp_out).parent_path().string();
  if (*exp_pol) out_folder = std::filesystem::path(pol_out).parent_path().string();
  NewFolderGuard folder_guard(out_folder);
  try {
    if (*doctor) {
      if (doctor_threads) torch::set_num_threads(*doctor_threads);
      auto report = run_doctor();
      fmt::print("{}", format_doctor(report));
    } else if (*gen) {
      if (gen_threads) torch::set_num_threads(*gen_threads);
      GenerateDataOptions o;
      o.dataset(gen_dataset).out(gen_out).config(gen_config).sets(gen_sets).cache_dir(gen_cache);
      if (gen->count("--samples")) o.samples(gen_samples);
      if (gen->count("--seed")) o.seed(static_cast<uint64_t>(gen_seed));
      if (gen->count("--test-fraction")) o.test_fraction(gen_test_fraction);
      run_generate_data(o);
    } else if (*rw) {
      check_output_file(rw_out, "--out");
      run_render_world(rw_config, rw_sets, static_cast<uint64_t>(rw_seed), rw_width, rw_out);
    } else if (*pre) {
      Config c = load_config(pre_config, pre_sets, pre_seed, pre_threads);
      const auto folder = RunFolderOptions().resume(pre_resume).force(pre_force).inputs({{"config", pre_config}});
      run_pretrain(read_pretrain_config(c), pre_out, folder);
    } else if (*exp_pol) {
      check_output_file(pol_out, "--out", /*create=*/true);
      run_export_policy(pol_ckpt, pol_out);
    } else if (*tr) {
      Config c = load_config(tr_config, tr_sets, tr_seed, tr_threads);
      const auto folder = RunFolderOptions().resume(tr_resume).force(tr_force).inputs({{"config", tr_config}});
      run_train(read_rl_config(c), tr_vae, tr_out, folder);
    } else if (*ev) {
      std::vector<std::string> names;
      std::stringstream ss(ev_policies);
      for (std::string p; std::getline(ss, p, ',');)
        if (!p.empty()) names.push_back(p);
      if (names.empty())
        return usage_error("evaluate: --policies names no policy (of: " + agents::policy_names_text() + ")");
      for (const auto& n : names)
        if (std::find(agents::policy_names().begin(), agents::policy_names().end(), n) == agents::policy_names().end())
          return usage_error(
              fmt::format("evaluate: --policies: unknown policy '{}' (known: {})", n, agents::policy_names_text()));
      if (ev_seed) ev_sets.push_back(fmt::format("evaluate.seed={}", *ev_seed));
      if (ev_threads) ev_sets.push_back(fmt::format("threads={}", *ev_threads));
      fmt::print("{}", run_evaluate(ev_ckpt, names, ev_episodes.value_or(0), ev_out, ev_decisions, ev_sets));
    } else if (*ex) {
      auto spec = read_experiment(ex_config);
      if (!ex_seeds.empty()) spec.seeds = ex_seeds;
      if (ex_threads)
        for (auto& s : spec.settings) s.sets.push_back(fmt::format("threads={}", *ex_threads));
      if (ex_report_only)
        fmt::print("{}", write_experiment_report(spec, ex_out));
      else
        run_experiment(spec, ex_out);
    } else if (*re) {
      if (re_threads) re_sets.push_back(fmt::format("threads={}", *re_threads));
      render_episode(
          re_ckpt, static_cast<uint64_t>(re_seed), re_out,
          RenderEpisodeOptions().policy(re_policy).width(re_width).fps(re_fps).video(!re_no_video).sets(re_sets));
    } else if (*exp_vae) {
      check_output_file(exp_out, "--out", /*create=*/true);
      run_export_vae(exp_ckpt, exp_out);
    }
    folder_guard.dismiss();
    return 0;
  } catch (const Interrupted& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return 128 + e.signal();
  } catch (const Error& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return kExitRunError;
  } catch (const c10::Error& e) {
    fmt::print(stderr, "m2as: LibTorch error: {}\n", e.what_without_backtrace());
    return kExitRunError;
  } catch (const std::exception& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return kExitRunError;
  }
}
