// Fault tests of `m2as pretrain` and `m2as train` (docs/design.md#reliability): SIGKILL at random
// moments and in the middle of checkpoint writes, then --resume, must finish with the numbers,
// summary and final files of an uninterrupted run with the same seed and threads; SIGTERM and
// SIGINT stop at the next epoch or round with a checkpoint; a write that fails (a file-size limit)
// names the file and keeps the last good checkpoint.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"
#include "trainers/process_util.h"
#include "trainers/train_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

namespace {

const char* kPretrainYaml =
    "seed: 3\nthreads: 1\n"
    "data: {dataset: mog, samples: 3000, test_fraction: 0.05}\n"
    "model: {trunk_hidden: [32], fusion_hidden: [16], decoder_hidden: [32]}\n"
    "train: {epochs: 10, batch_size: 128, checkpoint_every: 1}\n"
    "eval: {elbo_samples: 1}\n";

// metrics.csv without its timing columns (seconds*, *_per_second): the rest must be equal text.
std::string without_timing(const std::string& csv) {
  std::istringstream lines(csv);
  std::string line, out;
  std::vector<bool> keep;
  bool header = true;
  while (std::getline(lines, line)) {
    std::istringstream cells(line);
    std::string cell, kept;
    for (size_t i = 0; std::getline(cells, cell, ','); ++i) {
      if (header) keep.push_back(cell.rfind("seconds", 0) != 0 && cell.find("_per_second") == std::string::npos);
      if (i < keep.size() && keep[i]) kept += cell + ",";
    }
    header = false;
    out += kept + "\n";
  }
  return out;
}

std::string summary_without_timing(const fs::path& path) {
  auto j = nlohmann::json::parse(read_text(path));
  j.erase("seconds");
  return j.dump();
}

int data_rows(const fs::path& csv) {
  const std::string text = read_text(csv);
  const auto lines = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  return std::max(0, lines - 1);
}

// Runs m2as with `args` (and `env`), waits up to `seconds`; the exit status (128 + signal).
int run(const std::vector<std::string>& args, const fs::path& log, double seconds = 300,
        const std::map<std::string, std::string>& env = {}) {
  std::vector<std::string> argv{M2AS_CLI};
  argv.insert(argv.end(), args.begin(), args.end());
  return m2as::testing::wait_for(m2as::testing::spawn(argv, env, log.string()), seconds);
}

// Starts m2as, waits until `csv` holds `rows` rows (or the process ends), then `extra_ms` more,
// and sends `signal`. The exit status.
int signal_after(const std::vector<std::string>& args, const fs::path& log, const fs::path& csv, int rows, int extra_ms,
                 int signal) {
  std::vector<std::string> argv{M2AS_CLI};
  argv.insert(argv.end(), args.begin(), args.end());
  const auto p = m2as::testing::spawn(argv, {}, log.string());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(p.pid, &status, WNOHANG) == p.pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (data_rows(csv) >= rows) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(extra_ms));
  ::kill(p.pid, signal);
  return m2as::testing::wait_for(p, 120);
}

bool has_temporaries(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) return true;
  return false;
}

// One kill of the schedule: after `rows` rows plus a random delay, or (rows < 0) inside the
// -rows'th checkpoint write of the process (M2AS_FAULT_KILL_IN_WRITE).
struct Kill {
  int rows;
};

// Runs `command` into `out` with the kills of `schedule` (each start resumes when a checkpoint
// exists), then to the end; returns the number of runs SIGKILL ended. After every kill the
// checkpoint left behind (if any) reads.
template <class Read>
int killed_runs(const std::vector<std::string>& command, const fs::path& out, const std::vector<Kill>& schedule,
                Read read_checkpoint) {
  std::mt19937 rng(11);
  int killed = 0;
  for (size_t i = 0; i < schedule.size(); ++i) {
    auto args = command;
    if (fs::exists(out / "checkpoint.pt")) args.push_back("--resume");
    const fs::path log = out.parent_path() / fmt::format("{}_{}.log", out.filename().string(), i);
    int status;
    if (schedule[i].rows < 0) {
      status = run(args, log, 300, {{"M2AS_FAULT_KILL_IN_WRITE", fmt::format("checkpoint.pt:{}", -schedule[i].rows)}});
    } else {
      status = signal_after(args, log, out / "metrics.csv", schedule[i].rows,
                            std::uniform_int_distribution<int>(0, 250)(rng), SIGKILL);
    }
    if (status == 0) break;  // finished before the kill
    EXPECT_EQ(status, 128 + SIGKILL) << read_text(log);
    ++killed;
    if (fs::exists(out / "checkpoint.pt")) EXPECT_NO_THROW(read_checkpoint((out / "checkpoint.pt").string()));
  }
  auto args = command;
  args.push_back("--resume");
  const fs::path log = out.parent_path() / (out.filename().string() + "_final.log");
  EXPECT_EQ(run(args, log), 0) << read_text(log);
  return killed;
}

}  // namespace

TEST(Faults, PretrainKilledAtAnyMomentResumesToTheUninterruptedRun) {
  const auto dir = fresh_dir("faults_pretrain");
  std::ofstream(dir / "config.yaml") << kPretrainYaml;
  const auto command = [&](const std::string& out) {
    return std::vector<std::string>{"pretrain", "--config", (dir / "config.yaml").string(), "--out",
                                    (dir / out).string()};
  };
  ASSERT_EQ(run(command("whole"), dir / "whole.log"), 0) << read_text(dir / "whole.log");
  // Seven kills: at start-up, after 1, 3, 6 and 8 epochs (plus up to 250 ms), and twice inside a
  // checkpoint write (the process's 2nd, then its 1st).
  const int killed = killed_runs(command("killed"), dir / "killed", {{0}, {1}, {-2}, {3}, {-1}, {6}, {8}},
                                 [](const std::string& p) { VaeCheckpoint::read(p); });
  EXPECT_GE(killed, 6);
  EXPECT_EQ(without_timing(read_text(dir / "killed" / "metrics.csv")),
            without_timing(read_text(dir / "whole" / "metrics.csv")));
  EXPECT_EQ(data_rows(dir / "killed" / "metrics.csv"), 10);
  EXPECT_EQ(summary_without_timing(dir / "killed" / "summary.json"),
            summary_without_timing(dir / "whole" / "summary.json"));
  EXPECT_TRUE(read_text(dir / "killed" / "checkpoint.pt") == read_text(dir / "whole" / "checkpoint.pt"))
      << "the final checkpoint, bit for bit";
  EXPECT_FALSE(has_temporaries(dir / "killed"));
}

TEST(Faults, PretrainStopsCleanlyOnSigtermAndAFailedWriteKeepsTheLastCheckpoint) {
  const auto dir = fresh_dir("faults_stop");
  std::ofstream(dir / "config.yaml") << kPretrainYaml;
  const std::vector<std::string> command{"pretrain", "--config", (dir / "config.yaml").string(), "--out",
                                         (dir / "run").string()};
  ASSERT_EQ(signal_after(command, dir / "term.log", dir / "run" / "metrics.csv", 2, 0, SIGTERM), 128 + SIGTERM)
      << read_text(dir / "term.log");
  const std::string term = read_text(dir / "term.log");
  EXPECT_NE(term.find("stopped by SIGTERM after epoch"), std::string::npos) << term;
  EXPECT_NE(term.find("--resume"), std::string::npos) << term;
  const int64_t epoch = VaeCheckpoint::read((dir / "run" / "checkpoint.pt").string()).epoch();
  EXPECT_EQ(epoch, data_rows(dir / "run" / "metrics.csv")) << "the checkpoint holds the last epoch written";

  // A file-size limit of 8 KiB: the next checkpoint cannot be written. The command names the
  // file and the reason, exits 1 and leaves the checkpoint as it was.
  const std::string before = read_text(dir / "run" / "checkpoint.pt");
  auto resume = command;
  resume.push_back("--resume");
  std::string shell = "ulimit -f 8; exec";
  for (const auto& a : resume) shell += " '" + a + "'";
  const auto p =
      m2as::testing::spawn({"/bin/bash", "-c", shell.replace(shell.find("exec") + 5, 0, std::string(M2AS_CLI) + " ")},
                           {}, (dir / "full.log").string());
  EXPECT_EQ(m2as::testing::wait_for(p, 120), 1) << read_text(dir / "full.log");
  const std::string full = read_text(dir / "full.log");
  EXPECT_NE(full.find("checkpoint.pt: writing"), std::string::npos) << full;
  EXPECT_NE(full.find("File too large"), std::string::npos) << full;
  EXPECT_TRUE(read_text(dir / "run" / "checkpoint.pt") == before) << "the last good checkpoint, unchanged";
  EXPECT_FALSE(has_temporaries(dir / "run"));
  EXPECT_EQ(VaeCheckpoint::read((dir / "run" / "checkpoint.pt").string()).epoch(), epoch);
}

TEST(Faults, TrainKilledAtAnyMomentOrInterruptedResumesToTheUninterruptedRun) {
  const auto dir = fresh_dir("faults_train");
  std::ofstream(dir / "config.yaml") << m2as::testing::small_rl_yaml();
  const auto command = [&](const std::string& out) {
    return std::vector<std::string>{"train",
                                    "--config",
                                    (dir / "config.yaml").string(),
                                    "--vae",
                                    m2as::testing::tiny_vae().path,
                                    "--set",
                                    "train.rounds=8",
                                    "--set",
                                    "train.checkpoint_every=1",
                                    "--out",
                                    (dir / out).string()};
  };
  ASSERT_EQ(run(command("whole"), dir / "whole.log"), 0) << read_text(dir / "whole.log");
  const int killed = killed_runs(command("killed"), dir / "killed", {{0}, {1}, {-2}, {3}, {-1}, {5}, {7}},
                                 [](const std::string& p) { RLCheckpoint::read(p); });
  EXPECT_GE(killed, 6);
  EXPECT_EQ(without_timing(read_text(dir / "killed" / "metrics.csv")),
            without_timing(read_text(dir / "whole" / "metrics.csv")));
  EXPECT_EQ(data_rows(dir / "killed" / "metrics.csv"), 8);
  EXPECT_TRUE(read_text(dir / "killed" / "checkpoint.pt") == read_text(dir / "whole" / "checkpoint.pt"))
      << "the final checkpoint (networks, replay, generators), bit for bit";
  EXPECT_TRUE(read_text(dir / "killed" / "policy.pt") == read_text(dir / "whole" / "policy.pt"));
  EXPECT_FALSE(has_temporaries(dir / "killed"));

  // SIGINT (Ctrl-C) after 3 rounds: a checkpoint of the round, exit 130, and the resume completes
  // the same run.
  ASSERT_EQ(signal_after(command("interrupted"), dir / "int.log", dir / "interrupted" / "metrics.csv", 3, 0, SIGINT),
            128 + SIGINT)
      << read_text(dir / "int.log");
  EXPECT_NE(read_text(dir / "int.log").find("stopped by SIGINT after round"), std::string::npos);
  EXPECT_EQ(RLCheckpoint::read((dir / "interrupted" / "checkpoint.pt").string()).round(),
            data_rows(dir / "interrupted" / "metrics.csv"));
  auto resume = command("interrupted");
  resume.push_back("--resume");
  ASSERT_EQ(run(resume, dir / "int_resume.log"), 0) << read_text(dir / "int_resume.log");
  EXPECT_TRUE(read_text(dir / "interrupted" / "checkpoint.pt") == read_text(dir / "whole" / "checkpoint.pt"));
}
