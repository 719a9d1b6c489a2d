// metrics.csv (docs/design.md#run-folders): written a row at a time, appended to on --resume, read back.
#include "m2as/trainers/run/metrics_log.h"

#include <fmt/format.h>
#include <fmt/printf.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"

namespace m2as::trainers {

namespace {

namespace fs = std::filesystem;

std::string errno_text() { return std::strerror(errno); }

std::string join(const std::vector<std::string>& items, const char* sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i) out += sep;
    out += items[i];
  }
  return out;
}

// The cells of a CSV line (no quoting: CsvWriter writes numbers and plain names only).
std::vector<std::string> split_csv_line(const std::string& s) {
  std::vector<std::string> fields;
  std::stringstream ss(s);
  for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
  if (!s.empty() && s.back() == ',') fields.emplace_back();
  return fields;
}

// `%.9g`, enough digits to round-trip a float and plenty for metrics.
std::string format_g9(double v) { return fmt::sprintf("%.9g", v); }

}  // namespace

// ---------------------------------------------------------------------------------------------
CsvWriter::CsvWriter(std::string path, std::vector<std::string> columns, bool append)
    : path_(std::move(path)), columns_(std::move(columns)) {
  if (columns_.empty()) throw Error(fmt::format("{}: a CSV file needs at least one column", path_));
  std::set<std::string> seen;
  for (const auto& c : columns_) {
    if (c.empty() || c.find_first_of(",\"\r\n") != std::string::npos)
      throw Error(
          fmt::format("{}: CSV column name '{}': expected a non-empty name without "
                      "commas, quotes or line breaks",
                      path_, c));
    if (!seen.insert(c).second) throw Error(fmt::format("{}: CSV column '{}' appears twice in the header", path_, c));
  }
  const std::string header = join(columns_, ",");

  bool write_header = true;
  if (append && fs::exists(path_)) {
    std::ifstream in(path_, std::ios::binary);
    if (!in) throw Error(fmt::format("{}: cannot read the CSV file to append: {}", path_, errno_text()));
    std::string existing((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!existing.empty()) {
      std::string first = existing.substr(0, existing.find('\n'));
      if (!first.empty() && first.back() == '\r') first.pop_back();
      if (first != header)
        throw Error(fmt::format("{}: cannot append: expected the header '{}', found '{}'", path_, header, first));
      write_header = false;
    }
    out_.open(path_, std::ios::binary | std::ios::app);
    // A run killed mid-row leaves no newline at the end: start a fresh line.
    if (out_ && !existing.empty() && existing.back() != '\n') out_ << '\n';
  } else {
    out_.open(path_, std::ios::binary | std::ios::trunc);
  }
  if (!out_) throw Error(fmt::format("{}: cannot open the CSV file for writing: {}", path_, errno_text()));
  if (write_header) out_ << header << '\n';
  out_.flush();
  if (!out_) throw Error(fmt::format("{}: writing the CSV header failed: {}", path_, errno_text()));
}

void CsvWriter::write_row(const CsvRow& row) {
  std::string line;
  for (size_t i = 0; i < std::max(row.size(), columns_.size()); ++i) {
    if (i >= row.size() || i >= columns_.size() || row[i].first != columns_[i])
      throw Error(fmt::format("{}: a row of columns '{}' does not match the CSV header '{}'", path_,
                              join(csv_header(row), ","), join(columns_, ",")));
    if (i) line += ',';
    if (row[i].second) line += format_g9(*row[i].second);
  }
  write_line(line);
}

void CsvWriter::write_line(const std::string& line) {
  out_ << line << '\n';
  out_.flush();
  if (!out_) throw Error(fmt::format("{}: writing a CSV row failed: {}", path_, errno_text()));
}

std::vector<std::string> csv_header(const CsvRow& row) {
  std::vector<std::string> names;
  for (const auto& [name, value] : row) names.push_back(name);
  return names;
}

double csv_rounded(double v) { return std::isfinite(v) ? std::stod(format_g9(v)) : v; }

std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path) {
  std::map<std::string, std::vector<double>> out;
  std::ifstream in(path);
  if (!in) return out;
  std::vector<std::string> names;
  std::string line;
  if (!std::getline(in, line)) return out;
  names = split_csv_line(line);
  for (const auto& n : names) out[n];
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto fields = split_csv_line(line);
    for (size_t i = 0; i < names.size(); ++i) {
      double v = std::numeric_limits<double>::quiet_NaN();
      if (i < fields.size() && !fields[i].empty()) {
        try {
          v = std::stod(fields[i]);
        } catch (const std::exception&) {
        }
      }
      out[names[i]].push_back(v);
    }
  }
  return out;
}

std::map<int64_t, double> read_csv_column_by_row(const std::string& path, const std::string& name) {
  std::map<int64_t, double> out;
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return out;
  const auto names = split_csv_line(line);
  const auto col = static_cast<size_t>(std::find(names.begin(), names.end(), name) - names.begin());
  if (col == names.size()) return out;
  while (std::getline(in, line)) {
    const auto cells = split_csv_line(line);
    if (cells.size() <= col || cells[0].empty() || cells[col].empty()) continue;
    try {
      out[std::stoll(cells[0])] = std::stod(cells[col]);
    } catch (const std::exception&) {  // a cut-off row
    }
  }
  return out;
}

void keep_csv_rows_up_to(const std::string& path, int64_t last) {
  std::ifstream in(path);
  if (!in) return;
  std::string line, text;
  for (bool header = true; std::getline(in, line); header = false) {
    if (header) {
      text += line + "\n";
      continue;
    }
    if (line.empty()) continue;
    try {
      if (std::stoll(line.substr(0, line.find(','))) <= last) text += line + "\n";
    } catch (const std::exception&) {  // a cut-off row: drop it
    }
  }
  in.close();
  write_file_atomic(path, text);
}

}  // namespace m2as::trainers
