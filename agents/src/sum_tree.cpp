// Array-based sum / min tree of prioritised replay (Schaul et al. 2016; docs/design.md#replay).
#include "m2as/agents/sum_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "m2as/core/error.h"

namespace m2as::agents {

SumTree::SumTree(int64_t capacity) : capacity_(capacity), leaves_(1) {
  if (capacity <= 0) throw Error("SumTree: capacity must be positive, got " + std::to_string(capacity));
  while (leaves_ < capacity) leaves_ *= 2;
  sum_.assign(2 * leaves_, 0.0);
  min_.assign(2 * leaves_, std::numeric_limits<double>::infinity());
}

void SumTree::set(int64_t i, double p) {
  if (i < 0 || i >= capacity_)
    throw Error("SumTree: leaf " + std::to_string(i) + " outside [0, " + std::to_string(capacity_) + ")");
  if (!(p >= 0) || !std::isfinite(p))
    throw Error("SumTree: priority of leaf " + std::to_string(i) + " must be finite and >= 0, got " +
                std::to_string(p));
  int64_t node = leaves_ + i;
  sum_[node] = p;
  min_[node] = p;
  for (node /= 2; node >= 1; node /= 2) {
    sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
    min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
  }
}

double SumTree::get(int64_t i) const {
  if (i < 0 || i >= capacity_)
    throw Error("SumTree: leaf " + std::to_string(i) + " outside [0, " + std::to_string(capacity_) + ")");
  return sum_[leaves_ + i];
}

int64_t SumTree::find(double prefix) const {
  prefix = std::clamp(prefix, 0.0, std::nextafter(total(), 0.0));
  int64_t node = 1;
  while (node < leaves_) {
    const int64_t left = 2 * node;
    // Go right only if the prefix lies beyond the left sum and the right side holds mass (a
    // rounding excess must not lead into an empty subtree).
    if (prefix < sum_[left] || sum_[left + 1] <= 0) {
      node = left;
    } else {
      prefix -= sum_[left];
      node = left + 1;
    }
  }
  return std::min(node - leaves_, capacity_ - 1);
}

std::vector<double> SumTree::leaves() const {
  return std::vector<double>(sum_.begin() + leaves_, sum_.begin() + leaves_ + capacity_);
}

}  // namespace m2as::agents
