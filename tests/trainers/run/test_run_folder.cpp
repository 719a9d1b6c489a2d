// Tests of trainers/run/src/run_folder.cpp: the overwrite guard, --force, the resume config diff,
// SHA-256 against the FIPS 180-2 vectors, the provenance record and the empty-folder guard.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/core/version.h"
#include "m2as/trainers/run/run_folder.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::read_text;
using m2as::testing::TempDir;

TEST(RunFolder, AFolderHoldingARunIsRefusedWithoutResumeOrForce) {
  TempDir dir;
  const auto out = (dir.path / "run").string();
  EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions(), "train"));  // missing: a new run
  fs::create_directories(out);
  EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions(), "train"));  // empty: a new run
  std::ofstream(dir.path / "run" / "notes.txt") << "mine";
  EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions(), "train"));  // no run in it
  std::ofstream(dir.path / "run" / "metrics.csv") << "round\n";         // killed before its first checkpoint
  EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions(), "train"));
  for (const char* name : {"checkpoint.pt", "checkpoint.previous.pt"}) {
    std::ofstream(dir.path / "run" / name) << "x";
    const auto msg = error_of([&] { check_run_folder(out, RunFolderOptions(), "train"); });
    EXPECT_NE(msg.find("train: " + out + " already holds a run"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--resume"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--force"), std::string::npos) << msg;
    EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions().force(true), "train"));
    fs::remove(dir.path / "run" / name);
  }
}

TEST(RunFolder, ResumeNeedsACheckpointAndAFileIsNoFolder) {
  TempDir dir;
  const auto out = (dir.path / "run").string();
  fs::create_directories(out);
  const auto msg = error_of([&] { check_run_folder(out, RunFolderOptions().resume(true), "pretrain"); });
  EXPECT_NE(msg.find("--resume: " + out + " holds no checkpoint.pt"), std::string::npos) << msg;
  std::ofstream(dir.path / "run" / "checkpoint.previous.pt") << "x";  // the fallback counts
  EXPECT_NO_THROW(check_run_folder(out, RunFolderOptions().resume(true), "pretrain"));
  std::ofstream(dir.path / "file") << "x";
  const auto file = error_of([&] { check_run_folder((dir.path / "file").string(), RunFolderOptions(), "train"); });
  EXPECT_NE(file.find("is a file, not a folder"), std::string::npos) << file;
}

TEST(RunFolder, ForceRemovesTheRunFilesAndNothingElse) {
  TempDir dir;
  for (const auto& name : run_file_names()) std::ofstream(dir.path / name) << "old";
  std::ofstream(dir.path / "notes.txt") << "mine";
  fs::create_directories(dir.path / "eval");
  std::ofstream(dir.path / "eval" / "evaluation.json") << "{}";
  clear_run_folder(dir.path.string());
  for (const auto& name : run_file_names()) EXPECT_FALSE(fs::exists(dir.path / name)) << name;
  EXPECT_EQ(read_text(dir.path / "notes.txt"), "mine");
  EXPECT_TRUE(fs::exists(dir.path / "eval" / "evaluation.json"));
}

TEST(RunFolder, ForceRefusesToRemoveAnInputOfTheCommand) {
  TempDir dir;
  std::ofstream(dir.path / "checkpoint.pt") << "the M2VAE";
  std::ofstream(dir.path / "metrics.csv") << "epoch\n";
  const auto msg = error_of([&] {
    clear_run_folder(dir.path.string(), {{"config", ""}, {"vae", (dir.path / "." / "checkpoint.pt").string()}});
  });
  EXPECT_NE(msg.find("--force would remove"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(vae)"), std::string::npos) << msg;
  EXPECT_TRUE(fs::exists(dir.path / "metrics.csv"));  // refused before removing anything
  EXPECT_EQ(read_text(dir.path / "checkpoint.pt"), "the M2VAE");
}

TEST(RunFolder, ConfigChangesNameEveryChangedKeyOutsideTheAllowedOnes) {
  const std::string a =
      "seed: 1\nthreads: 1\ntrain: {rounds: 4, lr: 0.001}\nagent: {hidden: [64, 64]}\n"
      "distributed: {port: 1}\n";
  const std::string b =
      "seed: 2\nthreads: 2\ntrain: {rounds: 8, lr: 0.001}\nagent: {hidden: [64, 32]}\n"
      "distributed: {port: 2}\nenv: {travel_cost: 0.5}\n";
  EXPECT_TRUE(config_changes(a, a, {}).empty());
  const std::vector<std::string> expected{"agent.hidden: [64, 64] -> [64, 32]", "env.travel_cost: (absent) -> 0.5",
                                          "seed: 1 -> 2"};
  EXPECT_EQ(config_changes(a, b, {"threads", "train.rounds", "distributed."}), expected);
  // Without allowed keys every difference shows, in key order; an exact key is not a prefix.
  EXPECT_EQ(config_changes(a, b, {}).size(), 6u);
  EXPECT_EQ(config_changes(a, b, {"train.round", "distributed"}).size(), 6u);
  const auto msg = error_of([&] { check_resume_config("OUT/checkpoint.pt", a, b, {"threads", "train.rounds"}); });
  EXPECT_NE(msg.find("OUT/checkpoint.pt: --resume with a config that differs from the run's in 4 key(s)"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("seed: 1 -> 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("only threads, train.rounds may change"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  const auto prefix = error_of([&] { check_resume_config("c", a, b, {"threads", "distributed."}); });
  EXPECT_NE(prefix.find("only threads, distributed.* may change"), std::string::npos) << prefix;
  EXPECT_NO_THROW(
      check_resume_config("x", a, b, {"threads", "train.rounds", "distributed.", "seed", "agent.", "env."}));
  EXPECT_NO_THROW(check_resume_config("x", "", b, {}));  // a checkpoint without a stored config
}

TEST(RunFolder, Sha256MatchesTheStandardVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  TempDir dir;
  std::ofstream(dir.path / "f", std::ios::binary) << std::string("abc");
  EXPECT_EQ(sha256_file((dir.path / "f").string()), sha256_hex("abc"));
  EXPECT_NE(error_of([&] { sha256_file((dir.path / "missing").string()); }).find("missing: cannot read"),
            std::string::npos);
}

TEST(RunFolder, ProvenanceRecordsVersionCommandInputsAndMachine) {
  TempDir dir;
  const char* argv[] = {"m2as", "train", "--config", "c.yaml"};
  set_command_line(4, argv);
  std::ofstream(dir.path / "c.yaml") << "seed: 1\n";
  const auto j = run_provenance({{"config", (dir.path / "c.yaml").string()}, {"vae", ""}}, 3);
  EXPECT_EQ(j["m2as"]["version"], std::string(m2as::version()));
  EXPECT_EQ(j["m2as"]["commit"], std::string(m2as::git_commit()));
  EXPECT_FALSE(std::string(m2as::git_commit()).empty());
  EXPECT_EQ(j["command"], (std::vector<std::string>{"m2as", "train", "--config", "c.yaml"}));
  EXPECT_EQ(j["threads"], 3);
  EXPECT_TRUE(j["blas"].contains("kind"));
  EXPECT_FALSE(j["libtorch"].get<std::string>().empty());
  ASSERT_EQ(j["inputs"].size(), 1u);  // an empty path is no input
  EXPECT_EQ(j["inputs"][0]["role"], "config");
  EXPECT_EQ(j["inputs"][0]["bytes"], 8);
  EXPECT_EQ(j["inputs"][0]["sha256"], sha256_hex("seed: 1\n"));
  EXPECT_EQ(j["started"].get<std::string>().size(), 20u);  // 2026-12-18T06:00:00Z

  write_run_provenance(dir.path.string(), {}, 1, false);
  write_run_provenance(dir.path.string(), {}, 2, true);
  write_run_provenance(dir.path.string(), {}, 4, true);
  const auto written = nlohmann::json::parse(read_text(dir.path / "run.json"));
  EXPECT_EQ(written["threads"], 1);  // the first record stays
  ASSERT_EQ(written["resumes"].size(), 2u);
  EXPECT_EQ(written["resumes"][1]["threads"], 4);
  write_run_provenance(dir.path.string(), {}, 8, false);  // a new run starts the record again
  EXPECT_FALSE(nlohmann::json::parse(read_text(dir.path / "run.json")).contains("resumes"));
  // Another command writing into the folder (evaluate into a training run's) adds to "later".
  const char* evaluate[] = {"m2as", "evaluate", "--out", "x"};
  set_command_line(4, evaluate);
  write_run_provenance(dir.path.string(), {}, 1, false);
  const auto later = nlohmann::json::parse(read_text(dir.path / "run.json"));
  EXPECT_EQ(later["command"][1], "train");
  ASSERT_EQ(later["later"].size(), 1u);
  EXPECT_EQ(later["later"][0]["command"][1], "evaluate");
  set_command_line(0, argv);
}

TEST(RunFolder, NewFolderGuardRemovesTheEmptyFoldersItFoundMissing) {
  TempDir dir;
  const auto deep = dir.path / "a" / "b" / "c";
  {
    NewFolderGuard guard(deep.string());
    fs::create_directories(deep);
  }
  EXPECT_FALSE(fs::exists(dir.path / "a"));  // all three were made by the command, and are empty
  EXPECT_TRUE(fs::exists(dir.path));         // it existed before
  {
    NewFolderGuard guard(deep.string());
    fs::create_directories(deep);
    std::ofstream(deep / "checkpoint.pt") << "x";
  }
  EXPECT_TRUE(fs::exists(deep / "checkpoint.pt"));  // a folder with something in it stays
  fs::remove_all(dir.path / "a");
  {
    NewFolderGuard guard(deep.string());
    fs::create_directories(deep);
    guard.dismiss();
  }
  EXPECT_TRUE(fs::is_directory(deep));  // the command succeeded
  {
    NewFolderGuard guard(deep.string());  // existed before: never removed
  }
  EXPECT_TRUE(fs::is_directory(deep));
}
