// Tests of trainers/src/policy_evaluation.cpp: the most-informative-action rule by hand (a near-best
// candidate is right, NOP is right only when nothing is informative, padding does not count).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "m2as/trainers/policy_evaluation.h"

using namespace m2as;
using namespace m2as::trainers;

TEST(MostInformative, RuleByHand) {
  // Row 0: best 10, chosen 9.6 (>= 0.95 · 10): right. Row 1: chosen 9 < 9.5: wrong.
  // Row 2: nothing above the threshold, NOP chosen: right. Row 3: same gains, a candidate
  // chosen: wrong. Row 4: NOP although a candidate is informative: wrong. Row 5: padding (−1).
  auto gains = torch::tensor({{10.f, 9.6f, -1.f},
                              {10.f, 9.f, 1.f},
                              {0.05f, 0.01f, -1.f},
                              {0.05f, 0.01f, -1.f},
                              {2.f, 0.f, -1.f},
                              {3.f, -1.f, -1.f}});
  auto actions = torch::tensor({1, 1, 3, 0, 3, 0}, torch::kLong);
  auto right = most_informative(gains, actions, 3, 0.95, 0.1);
  EXPECT_TRUE(torch::equal(right, torch::tensor({true, false, true, false, false, true})));
}
