// A run's metrics file (docs/design.md#run-folders): metrics.csv, one row per epoch or round,
// appended to by a resumed run and read back by the plots and reports.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace m2as::trainers {

/// One row of a metrics file: every column with its value, in column order; nullopt leaves the
/// cell empty (a round without an evaluation, say). A row type lists its fields once, as a
/// CsvRow, and the file's header is that list's names (csv_header), so the two cannot drift.
using CsvRow = std::vector<std::pair<std::string, std::optional<double>>>;

/// The column names of `row`, in order.
std::vector<std::string> csv_header(const CsvRow& row);

/// A CSV file with a fixed header; one row per call. Re-opening an existing file with the same
/// header appends (used by --resume); values are written with full float precision.
class CsvWriter {
 public:
  CsvWriter(std::string path, std::vector<std::string> columns, bool append = false);
  /// A row of exactly the header's columns, in its order (m2as::Error naming both when they
  /// differ); nothing is written of a refused row.
  void write_row(const CsvRow& row);
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  void write_line(const std::string& line);
  std::string path_;
  std::vector<std::string> columns_;
  std::ofstream out_;
};

/// For --resume: keeps the header of the CSV file `path` and the rows whose first column (an
/// epoch or round number) is <= `last`, dropping rows a crashed run wrote after its checkpoint.
/// Does nothing when the file does not exist.
void keep_csv_rows_up_to(const std::string& path, int64_t last);

/// The columns of a CSV file of CsvWriter by name, each a value per row (NaN where the row left
/// it empty); empty when the file does not exist. The plots of a resumed run read every round.
std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path);

/// Column `name` of a CSV file whose first column counts rows (epoch, round), by that count;
/// rows that leave the cell empty are left out; empty when the file or the column is missing.
std::map<int64_t, double> read_csv_column_by_row(const std::string& path, const std::string& name);

/// `v` as CsvWriter writes it (9 significant digits) and read_csv_columns reads it back: what a
/// resumed run compares with values of rows written before.
double csv_rounded(double v);

}  // namespace m2as::trainers
