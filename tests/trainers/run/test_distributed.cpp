// Tests of trainers/run/src/process_group.cpp and of data-parallel `m2as pretrain`
// (docs/design.md#distributed): shards, the launcher's variables, shared noise, the collectives
// of two ranks in one process, and two-process pretraining started with variables set by hand and
// with torchrun: equal to one process, ranks bitwise equal, a killed rank named and resumed from.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/torch_modules/gaussian.h"
#include "m2as/trainers/run/process_group.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"
#include "trainers/process_util.h"
#include "trainers/two_ranks.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;
using m2as::testing::spawn;
using m2as::testing::two_ranks;
using m2as::testing::wait_for;

namespace {

// The variables LaunchInfo::from_environment reads.
constexpr const char* kLaunchVariables[] = {"RANK",
                                            "WORLD_SIZE",
                                            "LOCAL_RANK",
                                            "MASTER_ADDR",
                                            "MASTER_PORT",
                                            "SLURM_PROCID",
                                            "SLURM_NTASKS",
                                            "SLURM_LOCALID",
                                            "TORCHELASTIC_USE_AGENT_STORE",
                                            "TORCHELASTIC_RESTART_COUNT",
                                            "TORCHELASTIC_RUN_ID"};

// Sets the launch variables for one test (the others unset) and restores them after.
class ScopedEnv {
 public:
  explicit ScopedEnv(const std::map<std::string, std::string>& vars) {
    for (const char* name : kLaunchVariables) {
      if (const char* v = std::getenv(name)) saved_[name] = v;
      ::unsetenv(name);
    }
    for (const auto& [k, v] : vars) ::setenv(k.c_str(), v.c_str(), 1);
  }
  ~ScopedEnv() {
    for (const char* name : kLaunchVariables) ::unsetenv(name);
    for (const auto& [k, v] : saved_) ::setenv(k.c_str(), v.c_str(), 1);
  }

 private:
  std::map<std::string, std::string> saved_;
};

}  // namespace

TEST(Distributed, ShardsAreDisjointContiguousAndBalanced) {
  for (int64_t n : {0, 1, 5, 128, 129, 1000})
    for (int world : {1, 2, 3, 7}) {
      int64_t next = 0;
      for (int r = 0; r < world; ++r) {
        const auto [begin, end] = shard_rows(n, r, world);
        EXPECT_EQ(begin, next) << n << " " << world << " " << r;
        EXPECT_TRUE(end - begin == n / world || end - begin == n / world + 1);
        next = end;
      }
      EXPECT_EQ(next, n);
    }
  EXPECT_EQ(shard_rows(5, 0, 2), (std::pair<int64_t, int64_t>(0, 3)));
  EXPECT_EQ(shard_rows(5, 1, 2), (std::pair<int64_t, int64_t>(3, 5)));
}

TEST(Distributed, LaunchVariables) {
  {
    ScopedEnv none({});
    EXPECT_FALSE(LaunchInfo::from_environment().distributed());
  }
  {
    ScopedEnv torchrun({{"RANK", "1"},
                        {"WORLD_SIZE", "2"},
                        {"LOCAL_RANK", "1"},
                        {"MASTER_ADDR", "10.0.0.5"},
                        {"MASTER_PORT", "29400"},
                        {"TORCHELASTIC_USE_AGENT_STORE", "True"},
                        {"TORCHELASTIC_RESTART_COUNT", "3"},
                        {"TORCHELASTIC_RUN_ID", "none"}});
    const auto l = LaunchInfo::from_environment();
    EXPECT_EQ(l.rank, 1);
    EXPECT_EQ(l.world_size, 2);
    EXPECT_EQ(l.master_addr, "10.0.0.5");
    EXPECT_EQ(l.master_port, 29400);
    EXPECT_TRUE(l.agent_store);
    EXPECT_EQ(l.restart_count, 3);
    EXPECT_EQ(l.launcher, "torchrun");
  }
  {
    ScopedEnv slurm({{"SLURM_PROCID", "3"},
                     {"SLURM_NTASKS", "4"},
                     {"SLURM_LOCALID", "1"},
                     {"MASTER_ADDR", "node1"},
                     {"MASTER_PORT", "29500"}});
    const auto l = LaunchInfo::from_environment();
    EXPECT_EQ(l.rank, 3);
    EXPECT_EQ(l.world_size, 4);
    EXPECT_EQ(l.local_rank, 1);
    EXPECT_FALSE(l.agent_store);
    EXPECT_EQ(l.launcher, "slurm");
  }
  const auto error_of = [](const std::map<std::string, std::string>& vars) {
    ScopedEnv env(vars);
    try {
      LaunchInfo::from_environment();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}}).find("MASTER_ADDR and MASTER_PORT"), std::string::npos);
  EXPECT_NE(error_of({{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "1"}})
                .find("RANK='2' is not an integer in [0, 1]"),
            std::string::npos);
  EXPECT_NE(error_of({{"WORLD_SIZE", "2"}}).find("RANK"), std::string::npos);
  EXPECT_NE(error_of({{"RANK", "0"}, {"WORLD_SIZE", "x"}}).find("WORLD_SIZE='x'"), std::string::npos);
}

TEST(Distributed, ShardNoiseIsTheWholeBatchsNoise) {
  torch_modules::Gaussian q{torch::randn({10, 3}), torch::randn({10, 3})};
  auto g1 = at::make_generator<at::CPUGeneratorImpl>(7), g2 = at::make_generator<at::CPUGeneratorImpl>(7);
  auto whole = torch_modules::reparameterize(q, g1);
  torch_modules::Gaussian shard{q.mu.slice(0, 6, 10), q.logvar.slice(0, 6, 10)};
  auto part = torch_modules::reparameterize(shard, g2, {6, 10});
  EXPECT_TRUE(torch::equal(part, whole.slice(0, 6, 10)));
  // The generators moved alike: the next draws agree.
  EXPECT_TRUE(torch::equal(at::randn({4}, g1), at::randn({4}, g2)));
  auto g3 = at::make_generator<at::CPUGeneratorImpl>(7);
  EXPECT_TRUE(torch::equal(torch_modules::reparameterize(q, g3, {0, 10}), whole));
}

TEST(Distributed, CollectivesOfTwoRanks) {
  two_ranks([](ProcessGroup& g) {
    const int r = g.rank();
    EXPECT_EQ(g.world_size(), 2);
    EXPECT_EQ(g.tag(), fmt::format("rank {}/2: ", r));
    // Sums over tensors of two dtypes and several shapes, in place.
    auto a = torch::full({3, 2}, 1.0f + r), b = torch::arange(5, torch::kDouble) * (r + 1), c = torch::ones({1});
    g.allreduce_sum({a, b, c});
    EXPECT_TRUE(torch::equal(a, torch::full({3, 2}, 3.0f)));
    EXPECT_TRUE(torch::equal(b, torch::arange(5, torch::kDouble) * 3));
    EXPECT_EQ(c.item<float>(), 2.0f);
    auto m = torch::full({4}, 2.0f * r);
    g.allreduce_mean({m});
    EXPECT_TRUE(torch::equal(m, torch::ones({4})));
    auto x = torch::full({2}, static_cast<float>(r + 10));
    g.broadcast({x}, 1);
    EXPECT_TRUE(torch::equal(x, torch::full({2}, 11.0f)));
    EXPECT_EQ(g.broadcast_bytes(r == 0 ? std::string("main\0rank", 9) : "ignored"), std::string("main\0rank", 9));
    const auto parts = g.gather_bytes(std::string(static_cast<size_t>(1000 * r + 3), static_cast<char>('a' + r)));
    if (r == 0) {
      ASSERT_EQ(parts.size(), 2u);
      EXPECT_EQ(parts[0], "aaa");
      EXPECT_EQ(parts[1], std::string(1003, 'b'));
    } else {
      EXPECT_TRUE(parts.empty());
    }
    // The main rank's error reaches every rank.
    try {
      read_on_main(g, []() -> std::string { throw Error("runs/x/checkpoint.pt: no such file"); });
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), "runs/x/checkpoint.pt: no such file");
    }
    EXPECT_EQ(read_on_main(g, [] { return std::string("bytes"); }), "bytes");
    // Equal parameters pass; one bit of difference on rank 1 is named.
    auto p = torch::linspace(0, 1, 7);
    g.check_equal({p}, "p");
    if (r == 1) p[3] = std::nextafter(p[3].item<float>(), 2.0f);
    try {
      g.check_equal({p}, "the parameters after step 3");
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("the parameters after step 3 of rank 1 differ from rank 0's"),
                std::string::npos)
          << e.what();
    }
  });
}

TEST(Distributed, ALostRankIsNamedAndTheGroupRefusesMore) {
  two_ranks(
      [](ProcessGroup& g) {
        if (g.rank() == 1) return;  // leaves: its group closes its connections
        auto x = torch::ones({1000});
        try {
          g.allreduce_sum({x});
          ADD_FAILURE() << "the allreduce succeeded without rank 1";
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("rank 0 of 2: allreduce failed: rank 1 did not answer"),
                    std::string::npos)
              << e.what();
        }
        try {
          g.barrier();
          ADD_FAILURE() << "a collective after the failure";
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("a collective failed earlier"), std::string::npos) << e.what();
        }
      },
      6);
}

TEST(Distributed, OneProcessIsTheIdentity) {
  ScopedEnv none({});
  auto g = ProcessGroup::join(DistributedOptions());
  EXPECT_FALSE(g.distributed());
  EXPECT_EQ(g.tag(), "");
  auto a = torch::ones({3});
  g.allreduce_mean({a});
  g.broadcast({a});
  g.check_equal({a}, "a");
  EXPECT_TRUE(torch::equal(a, torch::ones({3})));
  EXPECT_EQ(g.gather_bytes("x"), std::vector<std::string>{"x"});
}

TEST(Distributed, MissingRankIsNamedAtTheRendezvous) {
  const int port = m2as::testing::free_port();
  LaunchInfo l;
  l.rank = 0, l.world_size = 2, l.master_port = port;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    ProcessGroup::join(DistributedOptions().timeout_seconds(2), l);
    ADD_FAILURE() << "joined without rank 1";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rank 1 did not join within 2 s"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
}

namespace {

const char* kMog =
    "seed: 3\nthreads: 1\n"
    "data: {dataset: mog, samples: 2000, test_fraction: 0.05}\n"
    "model: {trunk_hidden: [64], fusion_hidden: [32], decoder_hidden: [64]}\n"
    "eval: {elbo_samples: 1}\n";

std::string write_config(const fs::path& dir, const std::string& extra) {
  const auto path = (dir / "config.yaml").string();
  std::ofstream(path) << kMog << extra;
  return path;
}

std::vector<std::string> pretrain_args(const std::string& config, const fs::path& out, bool resume = false) {
  std::vector<std::string> a{M2AS_CLI, "pretrain", "--config", config, "--out", out.string()};
  if (resume) a.push_back("--resume");
  return a;
}

// Both ranks of a pretraining run started with RANK / WORLD_SIZE / … set by hand; their exit codes.
std::vector<int> run_two(const std::string& config, const fs::path& out, const fs::path& logs, bool resume = false) {
  const int port = m2as::testing::free_port();
  std::vector<m2as::testing::Process> p;
  for (int r = 0; r < 2; ++r)
    p.push_back(spawn(pretrain_args(config, out, resume), m2as::testing::rank_env(r, 2, port),
                      (logs / fmt::format("rank{}.log", r)).string()));
  return {wait_for(p[0], 300), wait_for(p[1], 300)};
}

std::vector<torch::Tensor> parameters_of(const fs::path& run) {
  auto model = VaeCheckpoint::read((run / "checkpoint.pt").string()).make_model();
  std::vector<torch::Tensor> out;
  for (const auto& p : model->parameters()) out.push_back(p.detach().clone());
  return out;
}

}  // namespace

TEST(DistributedPretrain, TwoRanksEqualOneRankAndStayBitwiseEqual) {
  const auto dir = fresh_dir("dist_pretrain");
  const auto config = write_config(dir, "train: {epochs: 1, batch_size: 128}\ndistributed: {check_parameters: true}\n");
  // 1 900 training rows: 14 batches of 128 split 64 / 64 and a last one of 108 split 54 / 54.
  ASSERT_EQ(std::system(fmt::format("{} pretrain --config {} --out {} > {} 2>&1", M2AS_CLI, config,
                                    (dir / "one").string(), (dir / "one.log").string())
                            .c_str()),
            0)
      << read_text(dir / "one.log");
  const auto rc = run_two(config, dir / "two", dir);
  ASSERT_EQ(rc, (std::vector<int>{0, 0})) << read_text(dir / "rank0.log") << read_text(dir / "rank1.log");
  // check_parameters compared every rank's parameters after every step; rank 1 said so and wrote nothing.
  EXPECT_NE(read_text(dir / "rank1.log").find("rank 1/2: pretrain: done (1 epochs)"), std::string::npos);
  const auto one = parameters_of(dir / "one"), two = parameters_of(dir / "two");
  ASSERT_EQ(one.size(), two.size());
  double worst = 0;
  for (size_t i = 0; i < one.size(); ++i) worst = std::max(worst, (one[i] - two[i]).abs().max().item<double>());
  EXPECT_LT(worst, 1e-5) << "largest parameter difference after an epoch";
  EXPECT_GT(worst, 0.0) << "two shards summed round differently from one batch; equal bits would mean one rank did "
                           "all the work";
  auto summary = nlohmann::json::parse(read_text(dir / "two" / "summary.json"));
  EXPECT_EQ(summary["processes"], 2);
  // The epoch's train loss over both shards is the one-process loss.
  const auto last_field = [](const std::string& csv, int column) {
    std::istringstream in(csv);
    std::string line, row;
    while (std::getline(in, line))
      if (!line.empty()) row = line;
    std::istringstream fields(row);
    std::string f;
    for (int c = 0; c <= column; ++c) std::getline(fields, f, ',');
    return std::stod(f);
  };
  EXPECT_NEAR(last_field(read_text(dir / "two" / "metrics.csv"), 3),
              last_field(read_text(dir / "one" / "metrics.csv"), 3), 1e-6);
}

TEST(DistributedPretrain, TorchrunLaunchesTheSameRun) {
  const auto dir = fresh_dir("dist_torchrun");
  const auto config = write_config(dir, "train: {epochs: 1, batch_size: 100}\ndistributed: {check_parameters: true}\n");
  const auto rc = run_two(config, dir / "by_hand", dir);
  ASSERT_EQ(rc, (std::vector<int>{0, 0})) << read_text(dir / "rank0.log") << read_text(dir / "rank1.log");
  // Debian's torchrun needs --redirects 1 --tee 1 --log_dir on Python 3.11 (docs/design.md#distributed).
  const auto cmd = fmt::format(
      "/usr/bin/python3 -m torch.distributed.run --nproc_per_node 2 --master_port {} --redirects 1 --tee 1 "
      "--log_dir {} --no_python {} pretrain --config {} --out {} > {} 2>&1",
      m2as::testing::free_port(), (dir / "torchrun_logs").string(), M2AS_CLI, config, (dir / "torchrun").string(),
      (dir / "torchrun.log").string());
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir / "torchrun.log");
  EXPECT_NE(read_text(dir / "torchrun.log").find("rank 1/2: pretrain: done"), std::string::npos)
      << read_text(dir / "torchrun.log");
  const auto a = parameters_of(dir / "by_hand"), b = parameters_of(dir / "torchrun");
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i])) << "parameter " << i;
}

TEST(DistributedPretrain, KilledRankIsNamedAndTheRunResumes) {
  const auto dir = fresh_dir("dist_kill");
  const auto config = write_config(
      dir, "train: {epochs: 40, batch_size: 128}\ndistributed: {check_parameters: true, timeout_seconds: 15}\n");
  const auto out = dir / "run";
  for (int victim : {1, 0}) {
    const int64_t start =
        fs::exists(out / "checkpoint.pt") ? VaeCheckpoint::read((out / "checkpoint.pt").string()).epoch() : 0;
    const int port = m2as::testing::free_port();
    std::vector<m2as::testing::Process> p;
    for (int r = 0; r < 2; ++r)
      p.push_back(spawn(pretrain_args(config, out, victim == 0), m2as::testing::rank_env(r, 2, port),
                        (dir / fmt::format("kill{}_rank{}.log", victim, r)).string()));
    // Kill the victim once the run has written a checkpoint past the one it started from.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline) {
      try {
        if (fs::exists(out / "checkpoint.pt") &&
            VaeCheckpoint::read((out / "checkpoint.pt").string()).epoch() >= start + 2)
          break;
      } catch (const Error&) {  // between the write and the rename: read again
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ::kill(p[victim].pid, SIGKILL);
    const auto killed = std::chrono::steady_clock::now();
    EXPECT_EQ(wait_for(p[victim], 30), 128 + SIGKILL);
    const int survivor = 1 - victim;
    const int rc = wait_for(p[survivor], 60);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    const auto log = read_text(p[survivor].log);
    EXPECT_EQ(rc, 1) << log;
    EXPECT_LT(seconds, 15.0 + 5.0) << "the survivor must stop within the timeout";
    EXPECT_NE(log.find(fmt::format("rank {} did not answer", victim)), std::string::npos) << log;
    EXPECT_NE(log.find("--resume"), std::string::npos) << log;
    // The last checkpoint is intact.
    const auto ck = VaeCheckpoint::read((out / "checkpoint.pt").string());
    EXPECT_GE(ck.epoch(), start + 2);
    EXPECT_LT(ck.epoch(), 40) << "the run ended before the kill; make it longer";
  }
  const auto rc = run_two(config, out, dir, /*resume=*/true);
  ASSERT_EQ(rc, (std::vector<int>{0, 0})) << read_text(dir / "rank0.log") << read_text(dir / "rank1.log");
  EXPECT_EQ(VaeCheckpoint::read((out / "checkpoint.pt").string()).epoch(), 40);
  EXPECT_NE(read_text(dir / "rank1.log").find("resuming"), std::string::npos);
  auto summary = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(summary["epochs"], 40);
}
