// Progress lines on stderr (docs/design.md#interfaces): rate, elapsed time and ETA of a long command.
#include "m2as/trainers/run/progress.h"

#include <fmt/format.h>
#include <fmt/printf.h>

#include <cmath>
#include <iostream>

namespace m2as::trainers {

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

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace m2as::trainers
