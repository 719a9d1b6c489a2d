// Tests of trainers/cli, the `m2as` command line: a bad config key or a corrupt checkpoint exits
// non-zero naming it and writes nothing; render-world writes its PNG; generate-data writes both
// splits (and nothing for a bad config); docs/reliability.md#bad-input's table of bad inputs, case by case.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "m2as/core/version.h"
#include "m2as/data/dataset.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

TEST(Cli, BadConfigKeyExitsNonZeroNamingTheKeyAndWritesNothing) {
  auto dir = fresh_dir("cli");
  std::ofstream(dir / "bad.yaml") << "train: {epohcs: 3}\n";
  const auto out = dir / "run";
  const auto cmd = std::string(M2AS_CLI) + " pretrain --config " + (dir / "bad.yaml").string() + " --out " +
                   out.string() + " > " + (dir / "log.txt").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(rc, 0);
  const auto log = read_text(dir / "log.txt");
  EXPECT_NE(log.find("m2as: "), std::string::npos) << log;
  EXPECT_NE(log.find("'train.epohcs'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

TEST(Cli, CorruptCheckpointExportFailsCleanly) {
  auto dir = fresh_dir("cli_export");
  std::ofstream(dir / "checkpoint.pt") << "garbage";
  const auto cmd = std::string(M2AS_CLI) + " export vae --checkpoint " + (dir / "checkpoint.pt").string() + " --out " +
                   (dir / "m.pt").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_NE(read_text(dir / "log.txt").find("checkpoint.pt: not a readable checkpoint file"), std::string::npos)
      << read_text(dir / "log.txt");
  EXPECT_FALSE(fs::exists(dir / "m.pt"));
  fs::remove_all(dir);
}

TEST(Cli, RenderWorldCommandWritesThePng) {
  auto dir = fresh_dir("render_cli");
  const auto out = dir / "world.png";
  const auto cmd = std::string(M2AS_CLI) + " render-world --config " + M2AS_SOURCE_DIR +
                   "/configs/env.yaml --seed 3 --width 700 --out " + out.string() + " > " + (dir / "log.txt").string() +
                   " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const cv::Mat img = cv::imread(out.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 700);
  // A bad key: non-zero exit, the key named, no image.
  const auto out2 = dir / "bad.png";
  const auto bad = std::string(M2AS_CLI) + " render-world --config " + M2AS_SOURCE_DIR +
                   "/configs/env.yaml --set world.sensors.lidar.beams=-3 --out " + out2.string() + " > " +
                   (dir / "log.txt").string() + " 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  const auto log = read_text(dir / "log.txt");
  EXPECT_NE(log.find("key 'world.sensors.lidar.beams'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out2));
  fs::remove_all(dir);
}

TEST(EnvCli, GenerateDataWritesBothSplitsAndABadConfigWritesNothing) {
  auto dir = fresh_dir("env_cli");
  std::ofstream(dir / "small.yaml") << "world: {objects: {count: 4}}\ndata: {samples: 120, generate: {worlds: 4}}\n";
  const auto out = dir / "data";
  const auto run = [&](const std::string& args) {
    const auto cmd = std::string(M2AS_CLI) + " generate-data " + args + " > " + (dir / "log.txt").string() + " 2>&1";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(run("--config " + (dir / "small.yaml").string() + " --out " + out.string() + " --samples 200 --seed 4"), 0)
      << read_text(dir / "log.txt");
  EXPECT_NE(read_text(dir / "log.txt").find("generate-data  samples 200/200"), std::string::npos)
      << read_text(dir / "log.txt");
  const auto train = data::load_dataset((out / "train.pt").string());
  const auto test = data::load_dataset((out / "test.pt").string());
  EXPECT_EQ(train.size() + test.size(), 200);
  EXPECT_EQ(train.modalities, (std::vector<std::string>{"camera", "lidar", "proximity"}));
  EXPECT_NE(read_text(out / "generate.yaml").find("seed: 4"), std::string::npos);

  std::ofstream(dir / "bad.yaml") << "world: {classes: [{name: a, colour: blue, shape: cone, material: matte}]}\n";
  const auto out2 = dir / "data2";
  EXPECT_NE(run("--config " + (dir / "bad.yaml").string() + " --out " + out2.string()), 0);
  EXPECT_NE(read_text(dir / "log.txt").find("bad.yaml: key 'world.classes[0].shape'"), std::string::npos)
      << read_text(dir / "log.txt");
  EXPECT_FALSE(fs::exists(out2));
  // The built-in data sets still work without a config.
  EXPECT_EQ(run("--dataset mog --samples 200 --out " + (dir / "mog").string()), 0) << read_text(dir / "log.txt");
  EXPECT_TRUE(fs::exists(dir / "mog" / "train.pt"));
  fs::remove_all(dir);
}

namespace {

struct BadCase {
  std::string what;               // the row of docs/reliability.md#bad-input
  std::vector<std::string> args;  // after `m2as`; OUT stands for the case's output path
  std::string expected;           // in the error line
  int status;                     // 1: the input is wrong, 2: the command line is
};

// Runs `m2as args` (OUT replaced by `out`); the exit status and the output.
std::pair<int, std::string> run_cli(std::vector<std::string> args, const fs::path& out, const fs::path& log) {
  std::string cmd = M2AS_CLI;
  for (auto& a : args) {
    if (const auto at = a.find("OUT"); at != std::string::npos) a.replace(at, 3, out.string());
    cmd += " '" + a + "'";
  }
  const int rc = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc), read_text(log)};
}

// The rows of docs/reliability.md#bad-input, with the inputs they need made in `dir`.
std::vector<BadCase> bad_cases(const fs::path& dir) {
  const std::string src = M2AS_SOURCE_DIR;
  const std::string dataset = src + "/tests/fuzz/corpus/dataset/mog_train";
  const std::string rl = src + "/tests/fuzz/corpus/rl_checkpoint/class_kl_tiny";
  std::ofstream(dir / "empty.yaml") << "";
  {  // an M²VAE checkpoint of another data set's modalities (mog: a, b)
    torch_modules::M2VAE vae(
        torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({4}).fusion_hidden({4}).decoder_hidden({4}));
    torch::optim::Adam opt(vae->parameters());
    trainers::save_vae_checkpoint((dir / "mog_vae.pt").string(), vae, opt, at::make_generator<at::CPUGeneratorImpl>(1),
                                  1, "data: {dataset: mog}\n");
  }
  const std::string mog_vae = (dir / "mog_vae.pt").string();
  {  // a truncated RL checkpoint, and a map without free space
    const std::string bytes = read_text(rl);
    std::ofstream(dir / "cut.pt", std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
    std::ofstream(dir / "full.pgm", std::ios::binary) << "P5\n4 4\n255\n" << std::string(16, '\0');
    std::ofstream(dir / "full.yaml") << "image: full.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                        "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  }
  const std::string mog = src + "/configs/mog.yaml", env = src + "/configs/env.yaml",
                    rlc = src + "/configs/class_kl.yaml";
  const std::vector<BadCase> cases{
      {"config: no such file", {"pretrain", "--config", "/nonexistent.yaml", "--out", "OUT"}, "--config", 2},
      {"config: a folder", {"pretrain", "--config", dir.string(), "--out", "OUT"}, "--config", 2},
      {"config: an empty file",
       {"pretrain", "--config", (dir / "empty.yaml").string(), "--out", "OUT"},
       "empty.yaml: the configuration file is empty",
       1},
      {"config: a data set instead",
       {"pretrain", "--config", dataset, "--out", "OUT"},
       "mog_train: a binary file, not a YAML configuration",
       1},
      {"config: unknown key",
       {"pretrain", "--config", mog, "--set", "train.epohcs=3", "--out", "OUT"},
       "'train.epohcs'",
       1},
      {"config: zero batch",
       {"pretrain", "--config", mog, "--set", "train.batch_size=0", "--out", "OUT"},
       "'train.batch_size'",
       1},
      {"config: negative epochs",
       {"pretrain", "--config", mog, "--set", "train.epochs=-3", "--out", "OUT"},
       "'train.epochs'",
       1},
      {"config: NaN learning rate",
       {"pretrain", "--config", mog, "--set", "train.lr=.nan", "--out", "OUT"},
       "'train.lr'",
       1},
      {"config: 10^12 samples",
       {"pretrain", "--config", mog, "--set", "data.samples=1000000000000", "--out", "OUT"},
       "'data.samples'",
       1},
      {"config: 10^9 evaluation worlds",
       {"train", "--config", rlc, "--vae", mog_vae, "--set", "train.eval_episodes=1000000000", "--out", "OUT"},
       "'train.eval_episodes'",
       1},
      {"data set: no such folder",
       {"pretrain", "--config", env, "--set", "data.dir=/nonexistent", "--out", "OUT"},
       "/nonexistent",
       1},
      {"--vae: a data set",
       {"train", "--config", rlc, "--vae", dataset, "--out", "OUT"},
       "mog_train: not an m2as M²VAE checkpoint",
       1},
      {"--vae: an RL checkpoint",
       {"train", "--config", rlc, "--vae", rl, "--out", "OUT"},
       "class_kl_tiny: not an m2as M²VAE checkpoint",
       1},
      {"--vae: other modalities",
       {"train", "--config", rlc, "--vae", mog_vae, "--out", "OUT"},
       "mog_vae.pt: this M2VAE does not fit the config's world",
       1},
      {"--vae: a folder",
       {"train", "--config", rlc, "--vae", dir.string(), "--out", "OUT"},
       "expected a checkpoint file, got a folder",
       1},
      {"--vae: missing", {"train", "--config", rlc, "--out", "OUT"}, "train: --vae is required", 2},
      {"evaluate: a pretraining checkpoint",
       {"evaluate", "--checkpoint", mog_vae, "--out", "OUT"},
       "mog_vae.pt: not an m2as active-sensing checkpoint",
       1},
      {"evaluate: a truncated checkpoint",
       {"evaluate", "--checkpoint", (dir / "cut.pt").string(), "--out", "OUT"},
       "cut.pt: not a readable checkpoint file",
       1},
      {"export vae: an RL checkpoint",
       {"export", "vae", "--checkpoint", rl, "--out", "OUT"},
       "class_kl_tiny: not an m2as M²VAE checkpoint",
       1},
      {"export policy: a VAE checkpoint",
       {"export", "policy", "--checkpoint", mog_vae, "--out", "OUT"},
       "mog_vae.pt: not an m2as active-sensing checkpoint",
       1},
      {"map: no free cell",
       {"render-world", "--config", env, "--set", "world.map=" + (dir / "full.yaml").string(), "--out", "OUT"},
       "has no free cell",
       1},
      {"map: no such file",
       {"render-world", "--config", env, "--set", "world.map=/nonexistent.yaml", "--out", "OUT"},
       "/nonexistent.yaml",
       1},
      {"world: zero objects",
       {"generate-data", "--config", env, "--set", "world.objects.count=0", "--out", "OUT"},
       "'world.objects.count'",
       1},
      {"command: unknown option", {"pretrain", "--config", mog, "--out", "OUT", "--epochs", "3"}, "--epochs", 2},
      {"command: a typo", {"trian", "--config", rlc, "--out", "OUT"}, "did you mean 'm2as train'?", 2},
      {"command: a typo of a nested one",
       {"export", "polcy", "--checkpoint", rl, "--out", "OUT"},
       "did you mean 'm2as export policy'?",
       2},
      {"evaluate: --episodes 0",
       {"evaluate", "--checkpoint", rl, "--episodes", "0", "--out", "OUT"},
       "--episodes: expected a whole number from 1 to 1000000, got 0",
       2},
      {"evaluate: --episodes -1",
       {"evaluate", "--checkpoint", rl, "--episodes", "-1", "--out", "OUT"},
       "expected a whole number from 1 to 1000000, got -1",
       2},
      {"evaluate: --episodes 1.5",
       {"evaluate", "--checkpoint", rl, "--episodes", "1.5", "--out", "OUT"},
       "expected a whole number from 1 to 1000000, got '1.5'",
       2},
      {"evaluate: an unknown policy",
       {"evaluate", "--checkpoint", rl, "--policies", "dqn,greedyy", "--out", "OUT"},
       "unknown policy 'greedyy'",
       2},
      {"evaluate: a reference that is not evaluated",
       {"evaluate", "--checkpoint", rl, "--policies", "dqn,random", "--reference", "tour", "--out", "OUT"},
       "--reference 'tour' is not among --policies (dqn,random)",
       2},
      {"evaluate: --decisions-out under a file",
       {"evaluate", "--checkpoint", rl, "--episodes", "1", "--out", "OUT", "--decisions-out", dataset + "/d.pt"},
       "so the file cannot be written there",
       1},
      {"evaluate: a map that is missing",
       {"evaluate", "--checkpoint", rl, "--episodes", "1", "--set", "world.map=/nonexistent.yaml", "--out", "OUT"},
       "/nonexistent.yaml",
       1},
      {"render-world: --seed -1",
       {"render-world", "--config", env, "--seed", "-1", "--out", "OUT"},
       "--seed: expected a whole number >= 0, got -1",
       2},
      {"doctor: --threads -1", {"doctor", "--threads", "-1"}, "expected a whole number from 1 to 256, got -1", 2},
      {"generate-data: --samples -5",
       {"generate-data", "--samples", "-5", "--out", "OUT"},
       "--samples: expected a whole number from 10 to 100000000, got -5",
       2},
      {"pretrain: --resume with --force",
       {"pretrain", "--config", mog, "--out", "OUT", "--resume", "--force"},
       "excludes",
       2},
  };
  return cases;
}

}  // namespace

TEST(BadInput, EveryCaseOfTheBadInputTableGetsOneLineAnExitStatusAndWritesNothing) {
  const auto dir = fresh_dir("bad_input");
  const auto cases = bad_cases(dir);
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    const fs::path out = dir / fmt::format("out{}", i);
    const auto [status, output] = run_cli(c.args, out, dir / fmt::format("case{}.log", i));
    EXPECT_EQ(status, c.status) << c.what << "\n" << output;
    std::vector<std::string> errors;
    std::istringstream lines(output);
    for (std::string line; std::getline(lines, line);)
      if (line.rfind("m2as: ", 0) == 0) errors.push_back(line);
    ASSERT_EQ(errors.size(), 1u) << c.what << "\n" << output;
    EXPECT_NE(errors[0].find(c.expected), std::string::npos) << c.what << ": '" << c.expected << "' not in\n" << output;
    EXPECT_LT(errors[0].size(), 400u) << c.what << ": a long message\n" << output;
    EXPECT_EQ(output.find("LibTorch error"), std::string::npos) << c.what << "\n" << output;
    EXPECT_FALSE(fs::exists(out)) << c.what << ": wrote " << out;
  }
}

TEST(Cli, VersionHelpAndExitStatusSayWhatTheyShould) {
  const auto dir = fresh_dir("cli_help");
  const auto run = [&](std::vector<std::string> args) { return run_cli(std::move(args), dir, dir / "log.txt"); };
  const auto [version_status, version] = run({"--version"});
  EXPECT_EQ(version_status, 0);
  EXPECT_NE(version.find(fmt::format("m2as {} (commit {})", m2as::version(), m2as::git_commit())), std::string::npos)
      << version;
  // Every option shows its default; what has none says where it comes from.
  const auto [gen_status, gen] = run({"generate-data", "--help"});
  EXPECT_EQ(gen_status, 0);
  for (const char* shown : {"60000", "0.01", ".cache/mnist-fashion", "mog"})
    EXPECT_NE(gen.find(shown), std::string::npos) << shown << "\n" << gen;
  const auto [train_status, train] = run({"train", "--help"});
  EXPECT_EQ(train_status, 0);
  EXPECT_NE(train.find("REQUIRED unless --resume"), std::string::npos) << train;
  EXPECT_NE(train.find("--force"), std::string::npos) << train;
  for (const auto& command : {"evaluate", "render-episode", "train", "pretrain", "generate-data", "experiment"}) {
    const auto [status, help] = run({command, "--help"});
    EXPECT_NE(help.find("--threads"), std::string::npos) << command;
    EXPECT_NE(help.find("--seed"), std::string::npos) << command;
  }
  const auto [main_status, main_help] = run({"--help"});
  EXPECT_EQ(main_status, 0);
  EXPECT_NE(main_help.find("Exit status: 0 done; 1 a run error"), std::string::npos) << main_help;
  const auto [render_status, render] = run({"render-episode", "--help"});
  for (const auto& name :
       {"dqn", "random", "nearest", "sweep", "tour", "oracle", "greedy", "greedy_stop", "clairvoyant"})
    EXPECT_NE(render.find(name), std::string::npos) << name;
  fs::remove_all(dir);
}

TEST(Cli, ExperimentTakesSeedsAndThreadsFromTheCommandLine) {
  const auto dir = fresh_dir("cli_experiment");
  const std::string file = (dir / "experiment.yaml").string(), src = M2AS_SOURCE_DIR;
  std::ofstream(file) << "vae: " << src << "/tests/fuzz/corpus/vae_checkpoint/env_tiny\nseeds: [1, 2]\nepisodes: 8\n"
                      << "baselines: [random]\nsettings:\n  a: {config: " << src << "/configs/class_kl.yaml}\n";
  // The report of no finished run, over the seeds the command line gives, in a folder it makes.
  const auto [status, output] =
      run_cli({"experiment", "--config", file, "--out", "OUT", "--seeds", "7,8", "--threads", "2", "--report-only"},
              dir / "exp", dir / "log.txt");
  ASSERT_EQ(status, 0) << output;
  const auto summary = nlohmann::json::parse(read_text(dir / "exp" / "summary.json"));
  EXPECT_EQ(summary["seeds"], (std::vector<int64_t>{7, 8}));
  const auto [bad, message] =
      run_cli({"experiment", "--config", file, "--out", "OUT", "--seeds", "7,-1"}, dir / "bad", dir / "log2.txt");
  EXPECT_EQ(bad, 2);
  EXPECT_NE(message.find("--seeds: expected a whole number >= 0, got -1"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(dir / "bad"));
  fs::remove_all(dir);
}
