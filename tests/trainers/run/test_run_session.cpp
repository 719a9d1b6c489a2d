// Tests of trainers/run/src/run_session.cpp, the lifecycle of a training command
// (docs/design.md#run-folders, #reliability): nothing is written before commit, commit writes the
// folder's record, a resume keeps the rows its checkpoint has seen and appends, --force never
// removes an input, checkpoints are saved when due, and a signal saves and stops.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "m2as/core/interrupt.h"
#include "m2as/trainers/run/run_session.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::read_text;
using m2as::testing::TempDir;

namespace {

RunSessionOptions options(const fs::path& out, RunFolderOptions folder = {}) {
  return RunSessionOptions("train", out.string()).folder(folder).unit("round").total(3).resume_keys({"train.rounds"});
}

CsvRow row(int64_t round, double loss) { return {{"round", static_cast<double>(round)}, {"loss", loss}}; }

}  // namespace

TEST(RunSession, NothingIsWrittenBeforeCommitAndCommitWritesTheFoldersRecord) {
  TempDir dir;
  const auto out = fs::path(dir.file("run"));
  const auto config = dir.file("config.yaml");
  std::ofstream(config) << "seed: 3\n";
  RunSession session(options(out, RunFolderOptions().inputs({{"config", config}})));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(session.path(RunFile::kMetrics), (out / "metrics.csv").string());
  session.commit({}, "seed: 3\n", csv_header(row(0, 0)), 0);
  EXPECT_EQ(read_text(out / "config.yaml"), "seed: 3\n");
  EXPECT_EQ(read_text(out / "metrics.csv"), "round,loss\n");
  const auto run = nlohmann::json::parse(read_text(out / "run.json"));
  ASSERT_EQ(run.at("inputs").size(), 1u);
  EXPECT_EQ(run["inputs"][0]["role"], "config");
  EXPECT_EQ(run["inputs"][0]["sha256"], sha256_file(config));
  session.log(row(1, 0.5));
  EXPECT_EQ(read_text(out / "metrics.csv"), "round,loss\n1,0.5\n");
  session.write_summary({{"rounds", 1}});
  EXPECT_EQ(nlohmann::json::parse(read_text(out / "summary.json"))["rounds"], 1);
}

TEST(RunSession, AFolderHoldingARunIsRefusedWithoutResumeOrForce) {
  TempDir dir;
  const auto out = fs::path(dir.file("run"));
  fs::create_directories(out);
  std::ofstream(out / "checkpoint.pt") << "x";
  const auto msg = error_of([&] { RunSession session(options(out)); });
  EXPECT_NE(msg.find("train: " + out.string() + " already holds a run"), std::string::npos) << msg;
  const auto none = fs::path(dir.file("empty"));
  const auto resume = error_of([&] { RunSession session(options(none, RunFolderOptions().resume(true))); });
  EXPECT_NE(resume.find("--resume: " + none.string() + " holds no checkpoint.pt"), std::string::npos) << resume;
}

TEST(RunSession, AResumeKeepsTheRowsItsCheckpointHasSeenAndAppends) {
  TempDir dir;
  const auto out = fs::path(dir.file("run"));
  fs::create_directories(out);
  std::ofstream(out / "checkpoint.pt") << "x";
  std::ofstream(out / "metrics.csv") << "round,loss\n1,0.5\n2,0.4\n3,0.3\n";  // 3: after the checkpoint
  std::ofstream(out / "run.json") << R"({"command": ["m2as", "train"]})";
  RunSession session(options(out, RunFolderOptions().resume(true)));
  EXPECT_TRUE(session.resuming());
  session.commit({}, "seed: 3\n", csv_header(row(0, 0)), 2);
  session.log(row(3, 0.25));
  EXPECT_EQ(read_text(out / "metrics.csv"), "round,loss\n1,0.5\n2,0.4\n3,0.25\n");
  const auto run = nlohmann::json::parse(read_text(out / "run.json"));
  EXPECT_EQ(run.at("resumes").size(), 1u);  // the first record kept, the resume's appended
  // Another header than the run's is refused, and the config is left as it was.
  RunSession again(options(out, RunFolderOptions().resume(true)));
  std::ofstream(out / "config.yaml") << "seed: 3\n";
  const auto msg = error_of([&] { again.commit({}, "seed: 4\n", {"round", "other"}, 3); });
  EXPECT_NE(msg.find("cannot append"), std::string::npos) << msg;
  EXPECT_EQ(read_text(out / "config.yaml"), "seed: 3\n");
}

TEST(RunSession, AResumedConfigMayDifferInTheResumeKeysOnly) {
  TempDir dir;
  RunSession session(options(dir.file("run")));
  const ResumeCheckpoint picked{"run/checkpoint.pt", ""};
  EXPECT_NO_THROW(session.check_resumed_config(picked, "train: {rounds: 3}\n", "train: {rounds: 9}\n"));
  const auto msg = error_of([&] { session.check_resumed_config(picked, "seed: 1\n", "seed: 2\n"); });
  EXPECT_NE(msg.find("run/checkpoint.pt: --resume with a config that differs from the run's in 1 key(s): seed: 1 -> 2"),
            std::string::npos)
      << msg;
}

TEST(RunSession, ForceRemovesTheOldRunsFilesButNeverAnInput) {
  TempDir dir;
  const auto out = fs::path(dir.file("run"));
  fs::create_directories(out);
  std::ofstream(out / "checkpoint.pt") << "old";
  std::ofstream(out / "notes.txt") << "mine";
  {
    RunSession session(options(out, RunFolderOptions().force(true)));
    const auto msg = error_of([&] { session.commit({{"vae", (out / "checkpoint.pt").string()}}, "", {"round"}, 0); });
    EXPECT_NE(msg.find("--force would remove"), std::string::npos) << msg;
    EXPECT_TRUE(fs::exists(out / "checkpoint.pt"));
  }
  RunSession session(options(out, RunFolderOptions().force(true)));
  session.commit({}, "", {"round"}, 0);
  EXPECT_FALSE(fs::exists(out / "checkpoint.pt"));
  EXPECT_TRUE(fs::exists(out / "notes.txt"));  // not a run file
}

TEST(RunSession, ACheckpointIsSavedWhenDueAndOnlyThen) {
  TempDir dir;
  RunSession session(options(dir.file("run")));
  session.commit({}, "", {"round"}, 0);
  int saves = 0;
  session.end_unit(1, false, [&] { ++saves; });
  EXPECT_EQ(saves, 0);
  session.end_unit(2, true, [&] { ++saves; });
  EXPECT_EQ(saves, 1);
}

// Its own suite: the signal stays received for the rest of the process.
TEST(RunSessionSignal, ASignalSavesTheUnitOnceAndStopsSayingHowToResume) {
  TempDir dir;
  RunSession session(options(dir.file("run")));
  session.commit({}, "", {"round"}, 0);
  install_interrupt_handlers();
  std::raise(SIGTERM);
  int saves = 0;
  try {
    session.end_unit(1, true, [&] { ++saves; });
    FAIL() << "no stop";
  } catch (const Interrupted& e) {
    EXPECT_EQ(e.signal(), SIGTERM);
    EXPECT_NE(std::string(e.what()).find("train: stopped by SIGTERM after round 1 of 3;"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("run the same command with --resume (not --force)"), std::string::npos);
  }
  EXPECT_EQ(saves, 1);                           // due: saved once, not again for the stop
  session.end_unit(3, false, [&] { ++saves; });  // the last unit: no stop, nothing to save
  EXPECT_EQ(saves, 1);
  try {
    session.end_unit(2, false, [&] { ++saves; });
  } catch (const Interrupted&) {
  }
  EXPECT_EQ(saves, 2);  // not due: saved for the stop
}
