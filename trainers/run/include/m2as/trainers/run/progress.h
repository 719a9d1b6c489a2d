// What a long command shows its user while it works (docs/design.md#interfaces): one line per
// epoch or round on stderr, with the rate, the elapsed time and an ETA.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace m2as::trainers {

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

/// `h:mm:ss`.
std::string format_duration(double seconds);

/// Seconds since `t`.
double seconds_since(std::chrono::steady_clock::time_point t);

}  // namespace m2as::trainers
