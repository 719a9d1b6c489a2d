// Tests of data/src/mog.cpp, the `mog` generator of docs/design.md#data-sets: sizes, normalisation, the
// class centres and spreads of the spec, coinciding classes, balance, determinism, bad options.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "data/dataset_util.h"
#include "m2as/data/dataset.h"
#include "m2as/data/mog.h"

using m2as::data::Dataset;
using m2as::testing::bit_equal;

namespace {

struct MogStats {
  torch::Tensor a, b, labels;                // train and test together
  torch::Tensor mean_a, mean_b, sd_a, sd_b;  // [10, 2] per class
};

const std::pair<Dataset, Dataset>& default_mog() {
  static const auto sets = m2as::data::make_mog();
  return sets;
}

const MogStats& default_stats() {
  static const MogStats s = [] {
    const auto& [train, test] = default_mog();
    MogStats m;
    m.a = torch::cat({train.inputs.at("a"), test.inputs.at("a")}).to(torch::kDouble);
    m.b = torch::cat({train.inputs.at("b"), test.inputs.at("b")}).to(torch::kDouble);
    m.labels = torch::cat({train.labels, test.labels});
    m.mean_a = torch::zeros({10, 2}, torch::kDouble);
    m.mean_b = torch::zeros_like(m.mean_a);
    m.sd_a = torch::zeros_like(m.mean_a);
    m.sd_b = torch::zeros_like(m.mean_a);
    for (int64_t c = 0; c < 10; ++c) {
      const auto rows = (m.labels == c).nonzero().view(-1);
      const auto xa = m.a.index_select(0, rows), xb = m.b.index_select(0, rows);
      m.mean_a[c] = xa.mean(0);
      m.mean_b[c] = xb.mean(0);
      m.sd_a[c] = xa.std(0);
      m.sd_b[c] = xb.std(0);
    }
    return m;
  }();
  return s;
}

// Raw (unnormalised) class centres of docs/design.md#data-sets.
torch::Tensor raw_centres_a() {
  const auto theta = torch::linspace(0.0, 2 * M_PI, 10, torch::kDouble);
  return torch::stack({theta.cos(), theta.sin()}, 1);
}
torch::Tensor raw_centres_b() {
  return torch::tensor({1.0,     .25, 0.0,     .5, 0.0,     1.0, 1.0 / 3, .25, 1.0 / 3, .75,
                        2.0 / 3, .5,  2.0 / 3, .5, 2.0 / 3, .5,  1.0,     .25, 1.0,     .75},
                       torch::kDouble)
      .reshape({10, 2});
}

// Least-squares fit mean = slope · raw + offset for one dimension; returns (slope, max residual).
std::pair<double, double> affine_fit(const torch::Tensor& raw, const torch::Tensor& mean) {
  const auto x = raw - raw.mean(), y = mean - mean.mean();
  const double slope = (x * y).sum().item<double>() / (x * x).sum().item<double>();
  const double resid = (y - slope * x).abs().max().item<double>();
  return {slope, resid};
}

}  // namespace

TEST(Mog, DefaultSplitIs59400TrainAnd600Test) {
  const auto& [train, test] = default_mog();
  EXPECT_EQ(train.size(), 59400);
  EXPECT_EQ(test.size(), 600);
  EXPECT_EQ(train.modalities, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(train.dim("a"), 2);
  EXPECT_EQ(train.dim("b"), 2);
  EXPECT_NO_THROW(train.validate("train"));
  EXPECT_NO_THROW(test.validate("test"));
}

TEST(Mog, EveryDimensionIsMinMaxNormalisedOverTheWholeSet) {
  const auto& s = default_stats();
  for (const auto& x : {s.a, s.b}) {
    for (int64_t d = 0; d < 2; ++d) {
      EXPECT_EQ(x.select(1, d).min().item<double>(), 0.0);
      EXPECT_EQ(x.select(1, d).max().item<double>(), 1.0);
    }
  }
}

TEST(Mog, CoincidingClassesShareTheirMeansOnlyInTheirModality) {
  const auto& s = default_stats();
  auto dist = [](const torch::Tensor& m, int i, int j) { return (m[i] - m[j]).norm().item<double>(); };
  EXPECT_LT(dist(s.mean_a, 0, 9), 0.01);  // θ_0 = 0 and θ_9 = 2π
  EXPECT_GT(dist(s.mean_b, 0, 9), 0.2);
  EXPECT_LT(dist(s.mean_b, 0, 8), 0.01);
  EXPECT_GT(dist(s.mean_a, 0, 8), 0.1);
  for (auto [i, j] : {std::pair{5, 6}, {6, 7}, {5, 7}}) {
    EXPECT_LT(dist(s.mean_b, i, j), 0.01) << i << " " << j;
    EXPECT_GT(dist(s.mean_a, i, j), 0.1) << i << " " << j;
  }
}

TEST(Mog, ClassMeansAreTheSpecCentresUpToThePerDimensionNormalisation) {
  const auto& s = default_stats();
  for (int64_t d = 0; d < 2; ++d) {
    const auto [slope_a, resid_a] = affine_fit(raw_centres_a().select(1, d), s.mean_a.select(1, d));
    const auto [slope_b, resid_b] = affine_fit(raw_centres_b().select(1, d), s.mean_b.select(1, d));
    EXPECT_GT(slope_a, 0.3) << "dim " << d;
    EXPECT_GT(slope_b, 0.5) << "dim " << d;
    EXPECT_LT(resid_a, 0.005) << "dim " << d;
    EXPECT_LT(resid_b, 0.005) << "dim " << d;
  }
}

TEST(Mog, ClassSpreadIsTheNoiseSdScaledByTheNormalisation) {
  const auto& s = default_stats();
  const double noise_a = m2as::data::MogOptions().noise_a(), noise_b = m2as::data::MogOptions().noise_b();
  for (int64_t d = 0; d < 2; ++d) {
    const double slope_a = affine_fit(raw_centres_a().select(1, d), s.mean_a.select(1, d)).first;
    const double slope_b = affine_fit(raw_centres_b().select(1, d), s.mean_b.select(1, d)).first;
    for (int64_t c = 0; c < 10; ++c) {
      EXPECT_NEAR(s.sd_a[c][d].item<double>() / slope_a, noise_a, 0.05 * noise_a) << c << " " << d;
      EXPECT_NEAR(s.sd_b[c][d].item<double>() / slope_b, noise_b, 0.05 * noise_b) << c << " " << d;
    }
  }
}

TEST(Mog, LabelsAreRoughlyUniform) {
  const auto counts = torch::bincount(default_stats().labels, {}, 10);
  ASSERT_EQ(counts.numel(), 10);
  for (int64_t c = 0; c < 10; ++c) {
    EXPECT_GT(counts[c].item<int64_t>(), 5600) << c;  // 6000 ± 5.5 sd
    EXPECT_LT(counts[c].item<int64_t>(), 6400) << c;
  }
}

TEST(Mog, SameSeedIsBitIdenticalOtherSeedDiffers) {
  const auto o = m2as::data::MogOptions().samples(5000).seed(11);
  const auto x = m2as::data::make_mog(o), y = m2as::data::make_mog(o);
  const auto z = m2as::data::make_mog(m2as::data::MogOptions().samples(5000).seed(12));
  for (const auto& m : {"a", "b"}) {
    EXPECT_TRUE(bit_equal(x.first.inputs.at(m), y.first.inputs.at(m))) << m;
    EXPECT_TRUE(bit_equal(x.second.inputs.at(m), y.second.inputs.at(m))) << m;
    EXPECT_FALSE(torch::equal(x.first.inputs.at(m), z.first.inputs.at(m))) << m;
  }
  EXPECT_TRUE(bit_equal(x.first.labels, y.first.labels));
  EXPECT_TRUE(bit_equal(x.second.labels, y.second.labels));
  EXPECT_FALSE(torch::equal(x.first.labels, z.first.labels));
  EXPECT_EQ(x.second.size(), 50);
}

TEST(Mog, BadOptionsNameTheOption) {
  using m2as::data::MogOptions;
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().samples(0)), "'samples'", "got 0");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().noise_a(-1)), "'noise_a'", "got -1");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().noise_b(NAN)), "'noise_b'");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().test_fraction(2)), "'test_fraction'");
}
