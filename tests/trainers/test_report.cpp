// Tests of trainers/src/report.cpp, the run-folder outputs of docs/design.md#interfaces: the metrics CSV
// (header, rows, append, truncated rows, bad columns), durations, progress lines, and the rows a
// resume keeps.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/report.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::kNaN;
using m2as::testing::read_text;
using m2as::testing::TempDir;

TEST(Csv, WritesHeaderAndRowsExactly) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  {
    CsvWriter csv(path, {"epoch", "loss", "acc"});
    EXPECT_EQ(csv.columns(), (std::vector<std::string>{"epoch", "loss", "acc"}));
    csv.write_row({{"epoch", 1}, {"loss", 0.5}, {"acc", 0.25}});
    csv.write_row({{"loss", 1.0 / 3.0}, {"epoch", 2}});  // acc missing: empty field
    // Each row is flushed: readable while the writer is still open.
    EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n");
    csv.write_row({{"epoch", 3}, {"loss", 1.25e-7}, {"acc", kNaN}});
  }
  EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n3,1.25e-07,nan\n");
}

TEST(Csv, WithoutAppendStartsAFreshFile) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 1}, {"reward", -2}});
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 7}});
  EXPECT_EQ(read_text(path), "step,reward\n7,\n");
}

TEST(Csv, AppendKeepsRowsAndHeaderOnce) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 1}, {"reward", 0.125}});
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 2}, {"reward", -3.5}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.125\n2,-3.5\n");
}

TEST(Csv, AppendAfterATruncatedRowStartsANewLine) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  write_file_atomic(path, "step,reward\n1,0.5\n2,0.");  // a run killed mid-row
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 3}, {"reward", 1}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.5\n2,0.\n3,1\n");
}

TEST(Csv, AppendChecksHeader) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 1}});
  const auto msg = error_of([&] { CsvWriter(path, {"step", "loss"}, true); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'step,loss'"), std::string::npos) << msg;    // expected
  EXPECT_NE(msg.find("'step,reward'"), std::string::npos) << msg;  // found
  EXPECT_EQ(read_text(path), "step,reward\n1,\n");                 // left untouched
}

TEST(Csv, UnknownColumnThrows) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter csv(path, {"step", "reward"});
  const auto msg = error_of([&] { csv.write_row({{"step", 1}, {"rewrad", 2}}); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'rewrad'"), std::string::npos) << msg;
  EXPECT_EQ(read_text(path), "step,reward\n");  // nothing half written
}

TEST(Csv, BadColumnNamesThrow) {
  TempDir dir;
  EXPECT_THROW(CsvWriter(dir.file("a.csv"), {}), m2as::Error);
  EXPECT_THROW(CsvWriter(dir.file("b.csv"), {"a,b"}), m2as::Error);
  EXPECT_THROW(CsvWriter(dir.file("c.csv"), {"a", "a"}), m2as::Error);
  const auto missing = dir.file("nope/d.csv");
  const auto msg = error_of([&] { CsvWriter(missing, {"a"}); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
}

// ---------------------------------------------------------------------------------------------
TEST(FormatDuration, HoursMinutesSeconds) {
  EXPECT_EQ(format_duration(0), "0:00:00");
  EXPECT_EQ(format_duration(59.4), "0:00:59");
  EXPECT_EQ(format_duration(61), "0:01:01");
  EXPECT_EQ(format_duration(3661), "1:01:01");
  EXPECT_EQ(format_duration(100 * 3600 + 5), "100:00:05");
  EXPECT_EQ(format_duration(-3), "0:00:00");
  EXPECT_EQ(format_duration(kNaN), "-:--:--");
}

TEST(Progress, PrintsOneLinePerUpdate) {
  Progress progress("pretrain", 3, "epoch");
  ::testing::internal::CaptureStderr();
  progress.update(1, 1000, {{"loss", 1.23456}, {"test", 0.5}});
  const std::string first = ::testing::internal::GetCapturedStderr();
  ::testing::internal::CaptureStderr();
  progress.update(2, 2000, {});
  const std::string second = ::testing::internal::GetCapturedStderr();
  ::testing::internal::CaptureStderr();
  progress.update(3, 2000, {});
  const std::string third = ::testing::internal::GetCapturedStderr();

  EXPECT_EQ(first.rfind("pretrain  epoch 1/3  loss 1.2346  test 0.5000  ", 0), 0u) << first;
  EXPECT_NE(first.find(" items/s  elapsed 0:00:00  eta -\n"), std::string::npos) << first;
  EXPECT_EQ(second.rfind("pretrain  epoch 2/3  ", 0), 0u) << second;
  EXPECT_TRUE(std::regex_search(second, std::regex("elapsed 0:00:00  eta 0:00:0[0-9]\n$"))) << second;
  EXPECT_NE(third.find("  eta 0:00:00\n"), std::string::npos) << third;
  for (const auto& line : {first, second, third}) {
    EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << line;
    EXPECT_EQ(line.find('\r'), std::string::npos) << line;
  }
  EXPECT_GE(progress.elapsed_seconds(), 0.0);
}

TEST(Progress, RateUsesKAndMSuffixes) {
  Progress progress("rl", 10, "step");
  ::testing::internal::CaptureStderr();
  progress.update(1, 1000000000, {});  // surely > 1M items/s
  const std::string line = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(std::regex_search(line, std::regex(" [0-9.]+M items/s "))) << line;
}

TEST(Resume, MetricsRowsAfterTheCheckpointAreDropped) {
  auto dir = fresh_dir("csv_rows");
  const auto path = (dir / "metrics.csv").string();
  std::ofstream(path) << "epoch,loss\n1,0.5\n2,0.4\n3,0.3\n4,0.2";  // 4: cut off by a crash
  keep_csv_rows_up_to(path, 2);
  EXPECT_EQ(read_text(path), "epoch,loss\n1,0.5\n2,0.4\n");
  keep_csv_rows_up_to((dir / "missing.csv").string(), 2);  // nothing to do
  EXPECT_FALSE(fs::exists(dir / "missing.csv"));
  fs::remove_all(dir);
}
