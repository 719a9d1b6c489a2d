// Helpers of the replay and n-step tests: numbered transitions whose every field tells which
// one it is, and a tensor's values as a vector.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "m2as/agents/transitions.h"

namespace m2as::testing {

constexpr int64_t kS = 3, kA = 4;

// n transitions numbered first, first + 1, …: state = (i, i, i), reward = i, action = i % A,
// head = i % 3, next_state = (i + 0.5, …), next_mask = a ≤ i % A, done = (i % 5 == 4).
inline agents::Transitions numbered(int64_t first, int64_t n) {
  auto i = torch::arange(first, first + n, torch::kFloat);
  auto il = torch::arange(first, first + n, torch::kLong);
  return {i.unsqueeze(1).expand({n, kS}).clone(),
          il.remainder(3),
          il.remainder(kA),
          i.clone(),
          (i + 0.5).unsqueeze(1).expand({n, kS}).clone(),
          torch::arange(kA).unsqueeze(0).le(il.remainder(kA).unsqueeze(1)),
          (il.remainder(5) == 4).to(torch::kFloat),
          torch::full({n}, 0.9)};
}

/// The values of `t` as floats, in row-major order.
inline std::vector<float> values(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

}  // namespace m2as::testing
