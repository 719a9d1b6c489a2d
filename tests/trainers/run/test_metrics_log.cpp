// Tests of trainers/run/src/metrics_log.cpp, metrics.csv of docs/design.md#run-folders: header, rows,
// append, truncated rows, bad columns, rows of a row type, a column by row, and the rows a resume keeps.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/run/metrics_log.h"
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
    csv.write_row(CsvRow{{"epoch", 1.0}, {"loss", 0.5}, {"acc", 0.25}});
    csv.write_row(CsvRow{{"epoch", 2.0}, {"loss", 1.0 / 3.0}, {"acc", std::nullopt}});  // acc: an empty field
    // Each row is flushed: readable while the writer is still open.
    EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n");
    csv.write_row(CsvRow{{"epoch", 3.0}, {"loss", 1.25e-7}, {"acc", kNaN}});
  }
  EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n3,1.25e-07,nan\n");
}

TEST(Csv, WithoutAppendStartsAFreshFile) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row(CsvRow{{"step", 1.0}, {"reward", -2.0}});
  CsvWriter(path, {"step", "reward"}).write_row(CsvRow{{"step", 7.0}, {"reward", std::nullopt}});
  EXPECT_EQ(read_text(path), "step,reward\n7,\n");
}

TEST(Csv, AppendKeepsRowsAndHeaderOnce) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}, true).write_row(CsvRow{{"step", 1.0}, {"reward", 0.125}});
  CsvWriter(path, {"step", "reward"}, true).write_row(CsvRow{{"step", 2.0}, {"reward", -3.5}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.125\n2,-3.5\n");
}

TEST(Csv, AppendAfterATruncatedRowStartsANewLine) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  write_file_atomic(path, "step,reward\n1,0.5\n2,0.");  // a run killed mid-row
  CsvWriter(path, {"step", "reward"}, true).write_row(CsvRow{{"step", 3.0}, {"reward", 1.0}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.5\n2,0.\n3,1\n");
}

TEST(Csv, AppendChecksHeader) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row(CsvRow{{"step", 1.0}, {"reward", std::nullopt}});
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
  const auto msg = error_of([&] { csv.write_row(CsvRow{{"step", 1.0}, {"rewrad", 2.0}}); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'step,rewrad'"), std::string::npos) << msg;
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

TEST(Csv, ARowOfARowTypeIsWrittenInItsOrderWithEmptyCellsForWhatItLacks) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  const CsvRow row{{"round", 1.0}, {"loss", std::nullopt}, {"eval_return", 0.25}};
  EXPECT_EQ(csv_header(row), (std::vector<std::string>{"round", "loss", "eval_return"}));
  {
    CsvWriter csv(path, csv_header(row));
    csv.write_row(row);
    csv.write_row(CsvRow{{"round", 2.0}, {"loss", 0.125}, {"eval_return", std::nullopt}});
  }
  EXPECT_EQ(read_text(path), "round,loss,eval_return\n1,,0.25\n2,0.125,\n");
}

TEST(Csv, ARowWhoseColumnsDifferFromTheHeaderIsRefusedNamingBoth) {
  TempDir dir;
  CsvWriter csv(dir.file("metrics.csv"), {"round", "loss"});
  const auto other_order = error_of([&] { csv.write_row(CsvRow{{"loss", 1.0}, {"round", 1.0}}); });
  EXPECT_NE(other_order.find("a row of columns 'loss,round' does not match the CSV header 'round,loss'"),
            std::string::npos)
      << other_order;
  EXPECT_FALSE(error_of([&] { csv.write_row(CsvRow{{"round", 1.0}}); }).empty());
  EXPECT_FALSE(error_of([&] { csv.write_row(CsvRow{{"round", 1.0}, {"loss", 1.0}, {"extra", 1.0}}); }).empty());
}

TEST(Csv, AColumnByRowLeavesOutEmptyCellsAndCutOffRows) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  std::ofstream(path) << "round,loss,eval_return\n1,0.5,\n2,0.4,1.5\n3,0.3,2.5\n4,0.2";
  const auto by_round = read_csv_column_by_row(path, "eval_return");
  EXPECT_EQ(by_round, (std::map<int64_t, double>{{2, 1.5}, {3, 2.5}}));
  EXPECT_EQ(read_csv_column_by_row(path, "loss").size(), 4u);
  EXPECT_TRUE(read_csv_column_by_row(path, "missing").empty());
  EXPECT_TRUE(read_csv_column_by_row(dir.file("none.csv"), "loss").empty());
}
