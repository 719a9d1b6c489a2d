// Tests of agents/src/sum_tree.cpp, the sum tree of the prioritised replay (docs/design.md#dqn): totals,
// prefix search, zero-priority leaves, no drift under many updates.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <vector>

#include "m2as/agents/sum_tree.h"
#include "m2as/core/error.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::generator;

namespace {
class SumTreeTest : public m2as::testing::OneThread {};
}  // namespace

TEST_F(SumTreeTest, TotalsAndPrefixSearch) {
  SumTree tree(5);  // not a power of two: 8 leaves inside
  const double p[] = {1, 2, 3, 4};
  for (int i = 0; i < 4; ++i) tree.set(i, p[i]);
  EXPECT_DOUBLE_EQ(tree.total(), 10.0);
  EXPECT_DOUBLE_EQ(tree.min(), 1.0);
  // Leaf i holds the prefixes [Σ_{j<i} p_j, Σ_{j≤i} p_j).
  EXPECT_EQ(tree.find(0.0), 0);
  EXPECT_EQ(tree.find(0.999), 0);
  EXPECT_EQ(tree.find(1.0), 1);
  EXPECT_EQ(tree.find(2.999), 1);
  EXPECT_EQ(tree.find(3.0), 2);
  EXPECT_EQ(tree.find(5.999), 2);
  EXPECT_EQ(tree.find(6.0), 3);
  EXPECT_EQ(tree.find(9.999), 3);
  EXPECT_EQ(tree.find(10.0), 3);  // clamped below the total: never the empty leaf 4
  EXPECT_EQ(tree.find(-1.0), 0);
  tree.set(1, 0.5);
  EXPECT_DOUBLE_EQ(tree.total(), 8.5);
  EXPECT_DOUBLE_EQ(tree.min(), 0.5);
  EXPECT_EQ(tree.find(1.4), 1);
  EXPECT_EQ(tree.find(1.5), 2);
  EXPECT_DOUBLE_EQ(tree.get(2), 3.0);
  EXPECT_DOUBLE_EQ(tree.get(4), 0.0);
  EXPECT_THROW(tree.set(5, 1.0), Error);
  EXPECT_THROW(tree.set(0, -1.0), Error);
}

TEST_F(SumTreeTest, NeverFindsAZeroPriorityLeaf) {
  SumTree tree(4);
  tree.set(1, 5.0);
  for (double prefix : {0.0, 2.5, 4.999999, 5.0, 7.0}) EXPECT_EQ(tree.find(prefix), 1) << prefix;
}

TEST_F(SumTreeTest, RepeatedUpdatesDoNotDrift) {
  SumTree tree(1000);
  std::vector<double> leaf(1000, 0.0);
  auto gen = generator(3);
  auto idx = at::randint(1000, {20000}, gen, torch::kLong);
  auto val = at::rand({20000}, gen, torch::kDouble);
  for (int64_t k = 0; k < 20000; ++k) {
    const int64_t i = idx[k].item<int64_t>();
    leaf[i] = val[k].item<double>() * 1e3;
    tree.set(i, leaf[i]);
  }
  double sum = 0;
  for (double v : leaf) sum += v;
  EXPECT_NEAR(tree.total(), sum, 1e-9 * sum);
}
