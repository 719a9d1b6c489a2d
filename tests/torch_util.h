// Helpers shared by the tests of the networks and agents: a one-thread fixture, seeded
// generators, and snapshots of a module's parameters.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace m2as::testing {

/// A fixture whose tests run on one thread (docs/design.md#numerics); suites derive from it.
class OneThread : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

/// A CPU generator seeded with `seed`.
inline at::Generator generator(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

/// Copies of every parameter of `net` (a module holder such as torch_modules::MultiHeadDQN).
template <class Net>
std::vector<torch::Tensor> snapshot(const Net& net) {
  std::vector<torch::Tensor> out;
  for (const auto& p : net->parameters()) out.push_back(p.detach().clone());
  return out;
}

/// Two snapshots hold the same tensors, bit for bit.
inline bool same(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (!torch::equal(a[i], b[i])) return false;
  return true;
}

}  // namespace m2as::testing
