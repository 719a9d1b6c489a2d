// Tests of torch_modules/src/subsets.cpp: the subsets of M modalities, their names and order, the derived
// ELBO weights by hand, and the mutual pairs.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "m2as/torch_modules/subsets.h"

using namespace m2as;

TEST(Subsets, EnumerationNamesAndOrderForThreeModalities) {
  std::vector<std::string> names{"camera", "lidar", "proximity"};
  std::vector<std::string> got;
  for (auto s : torch_modules::enumerate_subsets(3)) got.push_back(torch_modules::subset_name(s, names));
  EXPECT_EQ(got, (std::vector<std::string>{"camera", "lidar", "proximity", "camera_lidar", "camera_proximity",
                                           "lidar_proximity", "camera_lidar_proximity"}));
}

TEST(Subsets, DerivedWeightsByHand) {
  // M = 3: 1/3 on each unimodal ELBO, 1/6 on each pair, 1/3 on the triple.
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b001, 3, torch_modules::Weighting::kDerived), 1.0 / 3);
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b011, 3, torch_modules::Weighting::kDerived), 1.0 / 6);
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b101, 3, torch_modules::Weighting::kDerived), 1.0 / 6);
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b111, 3, torch_modules::Weighting::kDerived), 1.0 / 3);
  // M = 2: 1/2 everywhere.
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b01, 2, torch_modules::Weighting::kDerived), 0.5);
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b11, 2, torch_modules::Weighting::kDerived), 0.5);
  EXPECT_DOUBLE_EQ(torch_modules::subset_weight(0b11, 2, torch_modules::Weighting::kUniform), 1.0);
  // The derived weights of one size sum to 1/|S|·C(M,|S|)·C(M,|S|) = 1/|S|.
  double pairs = 0;
  for (auto s : torch_modules::enumerate_subsets(3))
    if (torch_modules::subset_size(s) == 2)
      pairs += torch_modules::subset_weight(s, 3, torch_modules::Weighting::kDerived);
  EXPECT_DOUBLE_EQ(pairs, 0.5);
}

TEST(Subsets, MutualPairsDifferByOneModality) {
  std::vector<std::string> names{"a", "b", "c"};
  std::vector<std::string> got;
  for (auto [b, a] : torch_modules::mutual_pairs(3))
    got.push_back(torch_modules::subset_name(b, names) + "|" + torch_modules::subset_name(a, names));
  EXPECT_EQ(got, (std::vector<std::string>{"a_b|a", "a_b|b", "a_c|a", "a_c|c", "b_c|b", "b_c|c", "a_b_c|a_b",
                                           "a_b_c|a_c", "a_b_c|b_c"}));
  EXPECT_EQ(torch_modules::mutual_pairs(2).size(), 2u);
  EXPECT_TRUE(torch_modules::mutual_pairs(1).empty());
}
