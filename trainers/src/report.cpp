// What a run leaves in its folder and shows its user (docs/design.md#interfaces): atomic file writes, metrics CSV,
// JSON summaries and one-line-per-update progress on stderr.
#include "m2as/trainers/report.h"

#include <fmt/format.h>
#include <fmt/printf.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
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

void CsvWriter::write_row(const std::map<std::string, double>& values) {
  for (const auto& [name, v] : values) {
    (void)v;
    bool known = false;
    for (const auto& c : columns_) known = known || c == name;
    if (!known)
      throw Error(fmt::format("{}: column '{}' is not in the CSV header '{}'", path_, name, join(columns_, ",")));
  }
  std::string line;
  for (size_t i = 0; i < columns_.size(); ++i) {
    if (i) line += ',';
    auto it = values.find(columns_[i]);
    if (it != values.end()) line += format_g9(it->second);
  }
  line += '\n';
  out_ << line;
  out_.flush();
  if (!out_) throw Error(fmt::format("{}: writing a CSV row failed: {}", path_, errno_text()));
}

// ---------------------------------------------------------------------------------------------
namespace {

double seconds_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Field values: four decimals for ordinary magnitudes, scientific when that would hide digits.
std::string format_field(double v) {
  if (!std::isfinite(v)) return fmt::format("{}", v);
  if (v == std::floor(v) && std::fabs(v) < 1e9) return fmt::format("{}", static_cast<int64_t>(v));
  const double a = std::fabs(v);
  if (a >= 1e-3 && a < 1e6) return fmt::sprintf("%.4f", v);
  return fmt::sprintf("%.4e", v);
}

std::string format_rate(double per_second) {
  if (per_second >= 1e6) return fmt::sprintf("%.1fM", per_second / 1e6);
  if (per_second >= 1e3) return fmt::sprintf("%.1fk", per_second / 1e3);
  if (per_second >= 10) return fmt::sprintf("%.0f", per_second);
  return fmt::sprintf("%.2f", per_second);
}

}  // namespace

Progress::Progress(std::string label, int64_t total, std::string unit, std::string item)
    : label_(std::move(label)), unit_(std::move(unit)), item_(std::move(item)), total_(total) {
  start_ = last_ = first_ = std::chrono::steady_clock::now();
}

double Progress::elapsed_seconds() const { return seconds_between(start_, std::chrono::steady_clock::now()); }

void Progress::update(int64_t done, int64_t items, const std::vector<std::pair<std::string, double>>& fields) {
  const auto now = std::chrono::steady_clock::now();
  std::string line = label_;
  line += fmt::format("  {} {}/{}", unit_, done, total_);
  for (const auto& [name, value] : fields) line += fmt::format("  {} {}", name, format_field(value));

  const double interval = seconds_between(last_, now);
  if (items > 0 && interval > 0)
    line += fmt::format("  {} {}/s", format_rate(static_cast<double>(items) / interval), item_);
  line += "  elapsed " + format_duration(seconds_between(start_, now));

  // ETA from the average rate of `done` since the first update (a resumed run starts at its
  // checkpoint, so counting from zero would overstate the rate).
  if (start_done_ < 0) {
    start_done_ = done;
    first_ = now;
  }
  if (done >= total_) {
    line += "  eta 0:00:00";
  } else if (done > start_done_ && seconds_between(first_, now) > 0) {
    const double rate = static_cast<double>(done - start_done_) / seconds_between(first_, now);
    line += "  eta " + format_duration(static_cast<double>(total_ - done) / rate);
  } else {
    line += "  eta -";
  }
  last_ = now;
  std::cerr << line << std::endl;
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds)) return "-:--:--";
  const auto total = static_cast<int64_t>(std::llround(std::max(0.0, seconds)));
  return fmt::format("{}:{:02}:{:02}", total / 3600, (total / 60) % 60, total % 60);
}

double csv_rounded(double v) { return std::isfinite(v) ? std::stod(format_g9(v)) : v; }

std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path) {
  std::map<std::string, std::vector<double>> out;
  std::ifstream in(path);
  if (!in) return out;
  std::vector<std::string> names;
  std::string line;
  const auto split = [](const std::string& s) {
    std::vector<std::string> fields;
    std::stringstream ss(s);
    for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
    if (!s.empty() && s.back() == ',') fields.emplace_back();
    return fields;
  };
  if (!std::getline(in, line)) return out;
  names = split(line);
  for (const auto& n : names) out[n];
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto fields = split(line);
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
