// The `m2as` command: sub-commands for every stage of the pipeline (SPEC §11). The only place
// that turns exceptions into messages and exit codes.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <torch/torch.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/data/dataset.h"
#include "m2as/data/mnist_fashion.h"
#include "m2as/data/mog.h"
#include "m2as/envs/env_data.h"
#include "m2as/envs/render.h"
#include "m2as/error.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/doctor.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/export.h"
#include "m2as/trainers/pretrain.h"
#include "m2as/trainers/active_sensing.h"
#include "m2as/trainers/export_policy.h"
#include "m2as/trainers/render_episode.h"
#include "m2as/trainers/rl_checkpoint.h"
#include "m2as/trainers/report.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;

namespace {

// Loads a config file and applies --set / --seed / --threads overrides (in that order).
Config load_config(const std::string& path, const std::vector<std::string>& sets,
                   const std::optional<int64_t>& seed, const std::optional<int>& threads) {
  Config c = Config::load(path);
  for (const auto& s : sets) c.apply_override(s);
  if (seed) c.apply_override(fmt::format("seed={}", *seed));
  if (threads) c.apply_override(fmt::format("threads={}", *threads));
  return c;
}

void make_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", dir, ec.message()));
}

}  // namespace

int main(int argc, char** argv) {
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
  gen->add_option("--config", gen_config, "the env data set from a YAML config (configs/env.yaml; world and data "
                  "sections); --samples, --seed, --test-fraction override data.*")->check(CLI::ExistingFile);
  gen->add_option("--set", gen_sets, "override a config key (with --config): --set world.objects.count=6");

  auto* rw = app.add_subcommand("render-world", "draw a world of a config (map, objects, robots, sensor rays, paths) as PNG");
  std::string rw_config, rw_out;
  std::vector<std::string> rw_sets;
  int64_t rw_seed = 1;
  int rw_width = 1000;
  rw->add_option("--config", rw_config, "YAML config with a world section (configs/env.yaml)")->required()->check(CLI::ExistingFile);
  rw->add_option("--out", rw_out, "output PNG")->required();
  rw->add_option("--seed", rw_seed, "the world's seed");
  rw->add_option("--set", rw_sets, "override a config key: --set world.map=../shared/maps/turtlebot3_world.yaml");
  rw->add_option("--width", rw_width, "image width in pixels")->check(CLI::Range(200, 20000));

  auto* pre = app.add_subcommand("pretrain", "train the M2VAE (SPEC §2) into a run folder");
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

  auto* tr = app.add_subcommand("train", "train the multi-headed DQN on the perceived environment (SPEC §5-§6)");
  std::string tr_config, tr_vae, tr_out;
  std::vector<std::string> tr_sets;
  std::optional<int64_t> tr_seed;
  std::optional<int> tr_threads;
  bool tr_resume = false;
  tr->add_option("--config", tr_config, "YAML config (configs/active_sensing.yaml)")->required()->check(CLI::ExistingFile);
  tr->add_option("--vae", tr_vae, "checkpoint.pt of `m2as pretrain` on the env data set");
  tr->add_option("--out", tr_out, "run folder")->required();
  tr->add_option("--set", tr_sets, "override a config key: --set train.rounds=50");
  tr->add_option("--seed", tr_seed, "seed (overrides the config's)");
  tr->add_option("--threads", tr_threads, "LibTorch threads (overrides the config's)");
  tr->add_flag("--resume", tr_resume, "continue from OUT/checkpoint.pt");

  auto* ev = app.add_subcommand("evaluate", "compare the learnt policy with the baselines (SPEC §7)");
  std::string ev_ckpt, ev_out, ev_policies = "dqn,random,nearest,sweep,oracle", ev_decisions;
  int64_t ev_episodes = 0;
  ev->add_option("--checkpoint", ev_ckpt, "checkpoint.pt of `m2as train`")->required();
  ev->add_option("--policies", ev_policies, "comma-separated: dqn,random,nearest,sweep,oracle,greedy,clairvoyant");
  ev->add_option("--episodes", ev_episodes, "episodes per policy (default: the config's evaluate.episodes)");
  ev->add_option("--out", ev_out, "folder for evaluation.json and evaluation.md")->required();
  ev->add_option("--decisions-out", ev_decisions, "also write every DQN decision (stored data form)");

  auto* re = app.add_subcommand("render-episode", "frames, episode.csv and a video of one greedy episode of a trained policy");
  std::string re_ckpt, re_out, re_policy = "dqn";
  int64_t re_seed = 1000000000;
  int re_width = 1000;
  double re_fps = 1.0;
  bool re_no_video = false;
  re->add_option("--checkpoint", re_ckpt, "checkpoint.pt of `m2as train`")->required();
  re->add_option("--seed", re_seed, "the episode's seed (evaluation seeds start at 1000000000)")->check(CLI::NonNegativeNumber);
  re->add_option("--out", re_out, "folder for frame_NNN.png, episode.csv and episode.avi")->required();
  re->add_option("--policy", re_policy, "dqn | nearest | sweep | random | oracle")
      ->check(CLI::IsMember({"dqn", "nearest", "sweep", "random", "oracle"}));
  re->add_option("--width", re_width, "frame width in pixels")->check(CLI::Range(200, 20000));
  re->add_option("--fps", re_fps, "frames per second of episode.avi")->check(CLI::PositiveNumber);
  re->add_flag("--no-video", re_no_video, "write only the frames and episode.csv");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*doctor) {
      if (doctor_threads > 0) torch::set_num_threads(doctor_threads);
      auto report = run_doctor();
      fmt::print("{}", format_doctor(report));
      return 0;
    }
    if (*gen) {
      std::pair<data::Dataset, data::Dataset> splits;
      std::string resolved;  // the env config as read
      if (!gen_config.empty()) {
        // The env data set (SPEC §3): everything is read and checked, and the data made, before
        // the folder is created, so a bad config writes nothing.
        if (gen->count("--dataset")) throw Error("generate-data: --config makes the env data set; drop --dataset");
        Config c = load_config(gen_config, gen_sets, std::nullopt, std::nullopt);
        if (gen->count("--samples")) c.apply_override(fmt::format("data.samples={}", gen_samples));
        if (gen->count("--seed")) c.apply_override(fmt::format("data.seed={}", gen_seed));
        if (gen->count("--test-fraction")) c.apply_override(fmt::format("data.test_fraction={}", gen_test_fraction));
        const EnvDataConfig cfg = read_env_data_config(c);
        resolved = cfg.resolved_yaml;
        gen_dataset = "env";
        Progress progress("generate-data", cfg.data.samples(), "samples", "samples");
        auto last = std::chrono::steady_clock::now();
        int64_t last_done = 0;
        splits = envs::make_env_dataset(cfg.world, cfg.data, [&](int64_t done, int64_t total) {
          const auto now = std::chrono::steady_clock::now();
          if (done < total && now - last < std::chrono::seconds(2)) return;
          progress.update(done, done - last_done, {});
          last = now, last_done = done;
        });
      } else if (gen_dataset == "mog")
        splits = data::make_mog(data::MogOptions().samples(gen_samples).test_fraction(gen_test_fraction).seed(gen_seed));
      else
        splits = data::make_mnist_fashion(
            data::MnistFashionOptions().cache_dir(gen_cache).test_fraction(gen_test_fraction).seed(gen_seed));
      make_dir(gen_out);
      data::save_dataset(splits.first, (fs::path(gen_out) / "train.pt").string());
      data::save_dataset(splits.second, (fs::path(gen_out) / "test.pt").string());
      if (!resolved.empty()) write_file_atomic((fs::path(gen_out) / "generate.yaml").string(), resolved);
      fmt::print(stderr, "generate-data: {}: {} train / {} test samples in {}\n", gen_dataset,
                 splits.first.size(), splits.second.size(), gen_out);
      return 0;
    }
    if (*rw) {
      Config c = load_config(rw_config, rw_sets, std::nullopt, std::nullopt);
      const auto options = read_world_section(c);
      const envs::World world = envs::make_world(options, static_cast<uint64_t>(rw_seed));
      const auto view = envs::approach_nearest_view(
          world, envs::RenderOptions().width(rw_width).title(fmt::format("world, seed {}", rw_seed)));
      const cv::Mat image = envs::render_world(world, view);
      const auto parent = fs::path(rw_out).parent_path();
      if (!parent.empty()) make_dir(parent.string());
      envs::write_png(image, rw_out);
      fmt::print(stderr, "render-world: {} ({} objects, {} robots, {}) -> {} ({}x{})\n", rw_config,
                 world.num_objects(), world.num_robots(), world.map.source(), rw_out, image.cols, image.rows);
      return 0;
    }
    if (*pre) {
      Config c = load_config(pre_config, pre_sets, pre_seed, pre_threads);
      run_pretrain(read_pretrain_config(c), pre_out, pre_resume);
      return 0;
    }
    if (*exp_pol) {
      auto ck = RLCheckpoint::read(pol_ckpt);
      Config c = Config::parse(ck.config_yaml(), pol_ckpt + " (its config)");
      const auto cfg = read_rl_config(c);
      auto vae = ck.make_vae();
      const int I = cfg.env.candidates();
      agents::DQNAgent agent(make_agent_options(cfg, cfg.env.state_dim(static_cast<int>(vae->options().latent_dim()),
                                                                       static_cast<int>(vae->num_modalities())),
                                                I + 1, vae->num_modalities()));
      ck.restore_agent(agent);
      export_policy(agent.online(), pol_out, vae->modality_names());
      fmt::print(stderr, "export: {} (round {}) -> {}\n", pol_ckpt, ck.round(), pol_out);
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
      fmt::print("{}", run_evaluate(ev_ckpt, names, ev_episodes, ev_out, ev_decisions));
      return 0;
    }
    if (*re) {
      render_episode(re_ckpt, static_cast<uint64_t>(re_seed), re_out,
                     RenderEpisodeOptions().policy(re_policy).width(re_width).fps(re_fps).video(!re_no_video));
      return 0;
    }
    if (*exp_vae) {
      auto ck = VaeCheckpoint::read(exp_ckpt);
      export_vae(ck.make_model(), exp_out);
      fmt::print(stderr, "export: {} (epoch {}) -> {}\n", exp_ckpt, ck.epoch(), exp_out);
      return 0;
    }
  } catch (const Error& e) {
    const std::string msg = e.what();  // some messages carry the prefix already
    fmt::print(stderr, "m2as: {}\n", msg.rfind("m2as: ", 0) == 0 ? msg.substr(6) : msg);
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
