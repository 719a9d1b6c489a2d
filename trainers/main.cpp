// The `m2as` command: sub-commands for every stage of the pipeline (docs/design.md#interfaces). The only place
// that turns exceptions into messages and exit codes.
#include <fmt/format.h>
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/core/memory.h"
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
#include "m2as/trainers/train.h"

using namespace m2as;
using namespace m2as::trainers;

namespace {

// Loads a config file and applies --set / --seed / --threads overrides (in that order).
Config load_config(const std::string& path, const std::vector<std::string>& sets, const std::optional<int64_t>& seed,
                   const std::optional<int>& threads) {
  Config c = Config::load(path, sets);
  if (seed) c.apply_override(fmt::format("seed={}", *seed));
  if (threads) c.apply_override(fmt::format("threads={}", *threads));
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  m2as::keep_freed_memory();           // tensors of a step are reused, not faulted in again (core/memory.h)
  m2as::install_interrupt_handlers();  // SIGINT / SIGTERM: checkpoint and stop (core/interrupt.h)
  CLI::App app{"m2as: learning active sensing with a perceived environment (M2VAE + multi-headed DQN)"};
  app.require_subcommand(1);

  auto* doctor = app.add_subcommand("doctor", "LibTorch version, threads and the BLAS really in use");
  int doctor_threads = 0;
  doctor->add_option("--threads", doctor_threads, "threads to measure with (default: LibTorch's)");

  auto* gen = app.add_subcommand("generate-data", "write a data set as DIR/train.pt and DIR/test.pt");
  std::string gen_dataset = "mog", gen_out, gen_cache = ".cache/mnist-fashion";
  int64_t gen_samples = 60000, gen_seed = 1;
  double gen_test_fraction = 0.01;
  gen->add_option("--dataset", gen_dataset, "mog | mnist-fashion")->check(CLI::IsMember({"mog", "mnist-fashion"}));
  gen->add_option("--out", gen_out, "output folder")->required();
  gen->add_option("--samples", gen_samples, "samples (mog; env: overrides data.samples)")->check(CLI::PositiveNumber);
  gen->add_option("--test-fraction", gen_test_fraction, "fraction in test.pt")->check(CLI::Range(1e-4, 0.5));
  gen->add_option("--seed", gen_seed, "seed");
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
  rw->add_option("--seed", rw_seed, "the world's seed");
  rw->add_option("--set", rw_sets, "override a config key: --set world.map=../shared/maps/turtlebot3_world.yaml");
  rw->add_option("--width", rw_width, "image width in pixels")->check(CLI::Range(200, 20000));

  auto* pre = app.add_subcommand("pretrain", "train the M2VAE (docs/design.md#m2vae) into a run folder");
  std::string pre_config, pre_out;
  std::vector<std::string> pre_sets;
  std::optional<int64_t> pre_seed;
  std::optional<int> pre_threads;
  bool pre_resume = false;
  pre->add_option("--config", pre_config, "YAML config (configs/mog.yaml)")->required()->check(CLI::ExistingFile);
  pre->add_option("--out", pre_out, "run folder")->required();
  pre->add_option("--set", pre_sets, "override a config key: --set train.epochs=5");
  pre->add_option("--seed", pre_seed, "seed (overrides the config's)");
  pre->add_option("--threads", pre_threads, "LibTorch threads (overrides the config's)");
  pre->add_flag("--resume", pre_resume, "continue from OUT/checkpoint.pt");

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
  bool tr_resume = false;
  tr->add_option("--config", tr_config, "YAML config (configs/active_sensing.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  tr->add_option("--vae", tr_vae, "checkpoint.pt of `m2as pretrain` on the env data set");
  tr->add_option("--out", tr_out, "run folder")->required();
  tr->add_option("--set", tr_sets, "override a config key: --set train.rounds=50");
  tr->add_option("--seed", tr_seed, "seed (overrides the config's)");
  tr->add_option("--threads", tr_threads, "LibTorch threads (overrides the config's)");
  tr->add_flag("--resume", tr_resume, "continue from OUT/checkpoint.pt");

  auto* ev = app.add_subcommand("evaluate", "compare the learnt policy with the baselines (docs/design.md#evaluation)");
  std::string ev_ckpt, ev_out, ev_policies = fmt::format("{}", fmt::join(agents::policy_names(), ",")), ev_decisions;
  int64_t ev_episodes = 0;
  ev->add_option("--checkpoint", ev_ckpt, "checkpoint.pt of `m2as train`")->required();
  ev->add_option("--policies", ev_policies, "comma-separated, of: " + agents::policy_names_text());
  ev->add_option("--episodes", ev_episodes, "episodes per policy (default: the config's evaluate.episodes)");
  ev->add_option("--out", ev_out, "folder for evaluation.json and evaluation.md")->required();
  ev->add_option("--decisions-out", ev_decisions, "also write every DQN decision (stored data form)");
  std::vector<std::string> ev_sets;
  ev->add_option("--set", ev_sets,
                 "override a world.*, env.* or evaluate.* key of the run: --set world.map=../shared/maps/office.yaml");

  auto* ex = app.add_subcommand("experiment",
                                "train and evaluate a grid of settings x seeds, then report over seeds (README)");
  std::string ex_config, ex_out;
  bool ex_report_only = false;
  ex->add_option("--config", ex_config, "experiment file, e.g. experiments/learnt_team.yaml")->required();
  ex->add_option("--out", ex_out, "folder of the runs and the report (finished runs are skipped)")->required();
  ex->add_flag("--report-only", ex_report_only, "only write the report of the runs that have finished");

  auto* re =
      app.add_subcommand("render-episode", "frames, episode.csv and a video of one greedy episode of a trained policy");
  std::string re_ckpt, re_out, re_policy = "dqn";
  int64_t re_seed = 1000000000;
  int re_width = 1000;
  double re_fps = 1.0;
  bool re_no_video = false;
  re->add_option("--checkpoint", re_ckpt, "checkpoint.pt of `m2as train`")->required();
  re->add_option("--seed", re_seed, "the episode's seed (evaluation seeds start at 1000000000)")
      ->check(CLI::NonNegativeNumber);
  re->add_option("--out", re_out, "folder for frame_NNN.png, episode.csv and episode.avi")->required();
  re->add_option("--policy", re_policy, "who plays: " + agents::policy_names_text())
      ->check(CLI::IsMember(agents::policy_names()));
  re->add_option("--width", re_width, "frame width in pixels")->check(CLI::Range(200, 20000));
  re->add_option("--fps", re_fps, "frames per second of episode.avi")->check(CLI::PositiveNumber);
  re->add_flag("--no-video", re_no_video, "write only the frames and episode.csv");
  std::vector<std::string> re_sets;
  re->add_option("--set", re_sets,
                 "override a world.*, env.* or evaluate.* key of the run: --set world.map=../shared/maps/office.yaml");

  // Exit status: 0 done, 1 a run error (a file, a key or a value found wrong), 2 a usage error (the
  // command line), 128 + N stopped by signal N after a checkpoint (core/interrupt.h).
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    fmt::print(stderr, "m2as: {} (m2as --help lists the commands, m2as COMMAND --help their options)\n", e.what());
    return 2;
  }
  try {
    if (*doctor) {
      if (doctor_threads > 0) torch::set_num_threads(doctor_threads);
      auto report = run_doctor();
      fmt::print("{}", format_doctor(report));
      return 0;
    }
    if (*gen) {
      if (!gen_config.empty() && gen->count("--dataset"))
        throw Error("generate-data: --config makes the env data set; drop --dataset");
      GenerateDataOptions o;
      o.dataset(gen_dataset).out(gen_out).config(gen_config).sets(gen_sets).cache_dir(gen_cache);
      if (gen->count("--samples")) o.samples(gen_samples);
      if (gen->count("--seed")) o.seed(static_cast<uint64_t>(gen_seed));
      if (gen->count("--test-fraction")) o.test_fraction(gen_test_fraction);
      run_generate_data(o);
      return 0;
    }
    if (*rw) {
      run_render_world(rw_config, rw_sets, static_cast<uint64_t>(rw_seed), rw_width, rw_out);
      return 0;
    }
    if (*pre) {
      Config c = load_config(pre_config, pre_sets, pre_seed, pre_threads);
      run_pretrain(read_pretrain_config(c), pre_out, pre_resume);
      return 0;
    }
    if (*exp_pol) {
      run_export_policy(pol_ckpt, pol_out);
      return 0;
    }
    if (*tr) {
      Config c = load_config(tr_config, tr_sets, tr_seed, tr_threads);
      run_train(read_rl_config(c), tr_vae, tr_out, tr_resume);
      return 0;
    }
    if (*ev) {
      std::vector<std::string> names;
      std::stringstream ss(ev_policies);
      for (std::string p; std::getline(ss, p, ',');)
        if (!p.empty()) names.push_back(p);
      fmt::print("{}", run_evaluate(ev_ckpt, names, ev_episodes, ev_out, ev_decisions, ev_sets));
      return 0;
    }
    if (*ex) {
      const auto spec = read_experiment(ex_config);
      if (ex_report_only)
        fmt::print("{}", write_experiment_report(spec, ex_out));
      else
        run_experiment(spec, ex_out);
      return 0;
    }
    if (*re) {
      render_episode(
          re_ckpt, static_cast<uint64_t>(re_seed), re_out,
          RenderEpisodeOptions().policy(re_policy).width(re_width).fps(re_fps).video(!re_no_video).sets(re_sets));
      return 0;
    }
    if (*exp_vae) {
      run_export_vae(exp_ckpt, exp_out);
      return 0;
    }
  } catch (const Interrupted& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return 128 + e.signal();
  } catch (const Error& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return 1;
  } catch (const c10::Error& e) {
    fmt::print(stderr, "m2as: LibTorch error: {}\n", e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return 1;
  }
  return 0;
}
