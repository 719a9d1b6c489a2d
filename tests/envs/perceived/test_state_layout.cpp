// Tests of envs/perceived/src/state_layout.cpp, the policy state's layout of docs/design.md#policy-state: its size and
// blocks for every option, the columns one slot's writer fills, and the column map of a slot permutation.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/envs/perceived/state_layout.h"

using namespace m2as;
using namespace m2as::envs;
using Field = StateLayout::Field;

namespace {

std::vector<Field> fields_of(const StateLayout& layout) {
  std::vector<Field> f;
  for (const auto& b : layout.blocks()) f.push_back(b.field);
  return f;
}

std::vector<int64_t> starts_of(const StateLayout& layout) {
  std::vector<int64_t> s;
  for (const auto& b : layout.blocks()) s.push_back(b.start);
  return s;
}

}  // namespace

TEST(StateLayout, SizeAndBlocksForEveryOptionCombination) {
  // I = 4 slots, D_z = 2, M = 3: μ 4 · 2 = 8 columns, D 4, σ 4 · 2 = 8, visit bits 4 · 3 = 12.
  const StateLayout paper(4, 2, 3, false, false), sigma(4, 2, 3, true, false), visits(4, 2, 3, false, true),
      both(4, 2, 3, true, true);
  EXPECT_EQ(paper.dim(), 12);
  EXPECT_EQ(paper.block_widths(), (std::vector<int64_t>{2, 1}));
  EXPECT_EQ(starts_of(paper), (std::vector<int64_t>{0, 8}));
  EXPECT_EQ(fields_of(paper), (std::vector<Field>{Field::kMean, Field::kDistance}));
  EXPECT_EQ(sigma.dim(), 20);
  EXPECT_EQ(sigma.block_widths(), (std::vector<int64_t>{2, 1, 2}));
  EXPECT_EQ(starts_of(sigma), (std::vector<int64_t>{0, 8, 12}));
  EXPECT_EQ(fields_of(sigma), (std::vector<Field>{Field::kMean, Field::kDistance, Field::kSigma}));
  EXPECT_EQ(visits.dim(), 24);
  EXPECT_EQ(visits.block_widths(), (std::vector<int64_t>{2, 1, 3}));
  EXPECT_EQ(starts_of(visits), (std::vector<int64_t>{0, 8, 12}));
  EXPECT_EQ(fields_of(visits), (std::vector<Field>{Field::kMean, Field::kDistance, Field::kVisits}));
  EXPECT_EQ(both.dim(), 32);
  EXPECT_EQ(both.block_widths(), (std::vector<int64_t>{2, 1, 2, 3}));
  EXPECT_EQ(starts_of(both), (std::vector<int64_t>{0, 8, 12, 20}));
  EXPECT_EQ(both.candidates(), 4);
  // The options' state_dim and candidate_blocks are the layout's.
  const auto options = PerceivedEnvOptions().candidates(4).include_sigma(true);
  EXPECT_EQ(options.state_dim(2, 3), 20);
  EXPECT_EQ(options.candidate_blocks(2, 3), (std::vector<int64_t>{2, 1, 2}));
  EXPECT_EQ(PerceivedEnvOptions().candidates(1).state_dim(16, 3), 17);
}

TEST(StateLayout, SlotWriterFillsTheSlotsColumnsOfEveryBlockAndNoOther) {
  // I = 3, D_z = 2, M = 2, σ and visit bits: μ at 0..5, D at 6..8, σ at 9..14, bits at 15..20.
  const StateLayout layout(3, 2, 2, true, true);
  ASSERT_EQ(layout.dim(), 21);
  std::vector<float> row(21, 0.f);
  const float mu[] = {0.5f, -1.f}, logvar[] = {0.f, std::log(4.f)};
  layout.write_slot(row.data(), 1, SlotValues{mu, logvar, 0.25, 0b10});
  std::vector<float> expected(21, 0.f);
  expected[2] = 0.5f, expected[3] = -1.f;  // μ of slot 1
  expected[7] = 0.25f;                     // D
  expected[11] = 1.f, expected[12] = 2.f;  // σ = exp(½ log σ²)
  expected[17] = 0.f, expected[18] = 1.f;  // bit 1 (modality 1) only
  for (int c = 0; c < 21; ++c) EXPECT_FLOAT_EQ(row[c], expected[c]) << "column " << c;
  // Without σ and bits only μ and D are written, and σ's and the bits' inputs are not read.
  const StateLayout paper(3, 2, 2, false, false);
  std::vector<float> short_row(9, 0.f);
  paper.write_slot(short_row.data(), 2, SlotValues{mu, nullptr, 0.75, 0});
  EXPECT_EQ(short_row, (std::vector<float>{0, 0, 0, 0, 0.5f, -1.f, 0, 0, 0.75f}));
}

TEST(StateLayout, PermutationColumnsAreAHandBuiltPermutation) {
  // I = 3, D_z = 2, M = 1, visit bits: μ at 0..5, D at 6..8, bits at 9..11. Slot i takes slot perm[i]'s entries:
  // perm (2, 0, 1) reads μ (4 5 | 0 1 | 2 3), D (8 | 6 | 7), bits (11 | 9 | 10); perm (0, 2, 1) swaps the last two.
  const StateLayout layout(3, 2, 1, false, true);
  const auto columns = layout.permutation_columns(torch::tensor({{2, 0, 1}, {0, 2, 1}}, torch::kLong));
  const auto expected =
      torch::tensor({{4, 5, 0, 1, 2, 3, 8, 6, 7, 11, 9, 10}, {0, 1, 4, 5, 2, 3, 6, 8, 7, 9, 11, 10}}, torch::kLong);
  EXPECT_TRUE(torch::equal(columns, expected)) << columns;
  EXPECT_THROW(layout.permutation_columns(torch::zeros({2, 4}, torch::kLong)), Error);  // 4 slots, not 3
  EXPECT_THROW(layout.permutation_columns(torch::zeros({3}, torch::kLong)), Error);
}

TEST(StateLayout, PermutingWithTheIdentityReturnsTheState) {
  for (bool sigma : {false, true})
    for (bool visits : {false, true}) {
      const StateLayout layout(4, 3, 2, sigma, visits);
      torch::manual_seed(3);
      const auto state = torch::randn({5, layout.dim()});
      const auto identity = torch::arange(4, torch::kLong).unsqueeze(0).repeat({5, 1});
      EXPECT_TRUE(torch::equal(state.gather(1, layout.permutation_columns(identity)), state))
          << "sigma " << sigma << ", visits " << visits;
    }
}

TEST(StateLayout, EntropyAndLegsBlocksComeLastAndTheirSlotWriterFillsThem) {
  // I = 3, D_z = 2, M = 2, entropy and legs: μ at 0..5, D at 6..8, H at 9..11, legs at 12..20 (slot i's row at 12 +
  // 3i).
  const StateLayout layout(3, 2, 2, false, false, true, true);
  ASSERT_EQ(layout.dim(), 21);
  EXPECT_EQ(layout.block_widths(), (std::vector<int64_t>{2, 1, 1, 3}));
  EXPECT_EQ(fields_of(layout), (std::vector<Field>{Field::kMean, Field::kDistance, Field::kEntropy, Field::kLegs}));
  EXPECT_EQ(starts_of(layout), (std::vector<int64_t>{0, 6, 9, 12}));
  EXPECT_TRUE(layout.has_legs());
  EXPECT_FALSE(StateLayout(3, 2, 2, true, true, true, false).has_legs());
  std::vector<float> row(21, 0.f);
  const float mu[] = {0.5f, -1.f}, legs[] = {0.1f, 0.f, 0.3f};
  layout.write_slot(row.data(), 1, SlotValues{mu, nullptr, 0.25, 0, 0.75, legs});
  std::vector<float> expected(21, 0.f);
  expected[2] = 0.5f, expected[3] = -1.f;                        // μ of slot 1
  expected[7] = 0.25f;                                           // D
  expected[10] = 0.75f;                                          // H
  expected[15] = 0.1f, expected[16] = 0.f, expected[17] = 0.3f;  // slot 1's legs to slots 0, 1, 2
  for (int c = 0; c < 21; ++c) EXPECT_FLOAT_EQ(row[c], expected[c]) << "column " << c;
  // The options carry both into the layout and the block widths.
  const auto options = PerceivedEnvOptions().candidates(3).include_entropy(true).include_legs(true);
  EXPECT_EQ(options.state_dim(2, 2), 21);
  EXPECT_EQ(options.candidate_blocks(2, 2), (std::vector<int64_t>{2, 1, 1, 3}));
}

TEST(StateLayout, PermutingTheLegsReordersRowsAndColumnsAlike) {
  // I = 3, D_z = 1, legs: μ at 0..2, D at 3..5, legs at 6..14 (entry (i, j) at 6 + 3i + j). perm (2, 0, 1): slot i
  // takes slot perm[i]'s entries, and its leg to slot j is what the leg (perm[i], perm[j]) was.
  const StateLayout layout(3, 1, 1, false, false, false, true);
  const auto columns = layout.permutation_columns(torch::tensor({{2, 0, 1}}, torch::kLong));
  std::vector<int64_t> expected{2, 0, 1, 5, 3, 4};
  const int perm[] = {2, 0, 1};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) expected.push_back(6 + 3 * perm[i] + perm[j]);
  EXPECT_TRUE(torch::equal(columns, torch::tensor(expected, torch::kLong).unsqueeze(0))) << columns;
  // A hand-written leg matrix, permuted through the layout, is P L Pᵀ.
  torch::manual_seed(4);
  auto legs = torch::rand({3, 3});
  auto state = torch::cat({torch::zeros({6}), legs.flatten()}).unsqueeze(0);
  auto permuted = state.gather(1, columns).narrow(1, 6, 9).view({3, 3});
  auto p = torch::tensor({2, 0, 1}, torch::kLong);
  EXPECT_TRUE(torch::equal(permuted, legs.index_select(0, p).index_select(1, p)));
}
