// The sum tree of prioritised experience replay (Schaul et al., "Prioritized Experience Replay",
// ICLR 2016; docs/design.md#replay): an array-based binary tree over `capacity` leaf priorities, with O(log n)
// update and prefix-sum search, and a parallel min tree for the importance-weight normaliser.
#pragma once

#include <cstdint>
#include <vector>

namespace m2as::agents {

class SumTree {
 public:
  /// `capacity` leaves, all with priority 0 (and not counted by min()).
  explicit SumTree(int64_t capacity);

  /// Sets leaf i to priority p >= 0 (finite); O(log n). Parents are recomputed from their
  /// children, so repeated updates do not accumulate rounding drift.
  void set(int64_t i, double p);
  /// Priority of leaf i (0 for a leaf never set).
  double get(int64_t i) const;
  /// Σ of all leaf priorities.
  double total() const { return sum_[1]; }
  /// Smallest priority among the leaves that were set (+inf when none was).
  double min() const { return min_[1]; }

  /// The leaf i whose cumulative range [Σ_{j<i} p_j, Σ_{j≤i} p_j) holds `prefix`; O(log n).
  /// `prefix` is clamped into [0, total()), and a leaf of priority 0 is never returned while
  /// total() > 0.
  int64_t find(double prefix) const;

  int64_t capacity() const { return capacity_; }
  /// All leaf priorities in index order (for checkpoints).
  std::vector<double> leaves() const;

 private:
  int64_t capacity_;
  int64_t leaves_;  // power of two >= capacity; leaf i is node leaves_ + i, the root node 1
  std::vector<double> sum_;
  std::vector<double> min_;
};

}  // namespace m2as::agents
