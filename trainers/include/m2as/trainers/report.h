// What a run shows its user and leaves in its folder besides its checkpoints: progress lines and
// metrics CSV (files are written atomically through core/atomic_file.h; JSON through nlohmann-json).
#pragma once

#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace m2as::trainers {

/// A CSV file with a fixed header; one row per call. Re-opening an existing file with the same
/// header appends (used by --resume); values are written with full float precision.
class CsvWriter {
 public:
  CsvWriter(std::string path, std::vector<std::string> columns, bool append = false);
  /// Missing columns are left empty; a column not in the header throws m2as::Error.
  void write_row(const std::map<std::string, double>& values);
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::ofstream out_;
};

/// One progress line per call to `update`, e.g.
/// `pretrain  epoch 3/30  loss 1.2345  test 1.2001  45.1k samples/s  eta 0:01:12`.
class Progress {
 public:
  /// `item` names what the rate counts (`samples` gives `… samples/s`).
  Progress(std::string label, int64_t total, std::string unit, std::string item = "items");
  /// `done` units finished so far (of `total`); `items` work items done since the last update
  /// (for the rate); `fields` extra name/value pairs shown in order.
  void update(int64_t done, int64_t items, const std::vector<std::pair<std::string, double>>& fields);
  double elapsed_seconds() const;

 private:
  std::string label_, unit_, item_;
  int64_t total_;
  std::chrono::steady_clock::time_point start_, last_;
  int64_t start_done_ = -1;
  std::chrono::steady_clock::time_point first_;  // time of the first update: the ETA baseline
};

/// For --resume: keeps the header of the CSV file `path` and the rows whose first column (an
/// epoch or round number) is <= `last`, dropping rows a crashed run wrote after its checkpoint.
/// Does nothing when the file does not exist.
void keep_csv_rows_up_to(const std::string& path, int64_t last);

/// The columns of a CSV file of CsvWriter by name, each a value per row (NaN where the row left
/// it empty); empty when the file does not exist. The plots of a resumed run read every round.
std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path);

/// `v` as CsvWriter writes it (9 significant digits) and read_csv_columns reads it back: what a
/// resumed run compares with values of rows written before.
double csv_rounded(double v);

/// `h:mm:ss`.
std::string format_duration(double seconds);

}  // namespace m2as::trainers
