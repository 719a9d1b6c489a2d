// Tests of trainers/evaluation/src/statistics.cpp (docs/design.md#metrics): Student's t, and the paired bootstrap
// interval against known answers: a constant difference, what pairing removes, its coverage of a known mean, its
// agreement with Student's t on many pairs, and what the two-stage (clustered) draw adds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/core/random.h"
#include "m2as/trainers/evaluation/statistics.h"

using namespace m2as;
using namespace m2as::trainers;

namespace {

// Standard normal draws by Box–Muller on a splitmix64 sequence (the same on every platform).
class Normal {
 public:
  explicit Normal(uint64_t seed) : state_(seed) {}
  double operator()() {
    const double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  double uniform() {
    state_ = splitmix64(state_);
    return (static_cast<double>(state_ >> 11) + 0.5) / 9007199254740992.0;
  }
  uint64_t state_;
};

std::vector<double> draws(Normal& z, size_t n, double mean, double sd) {
  std::vector<double> v(n);
  for (auto& x : v) x = mean + sd * z();
  return v;
}

}  // namespace

TEST(Statistics, StudentTQuantilesAndTheMeansInterval) {
  EXPECT_DOUBLE_EQ(student_t975(1), 12.706);
  EXPECT_DOUBLE_EQ(student_t975(30), 2.042);
  EXPECT_NEAR(student_t975(60), 2.000, 1e-3);  // tables: 2.000
  EXPECT_NEAR(student_t975(1000000), 1.960, 1e-3);
  const Stat s = stat_of({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_NEAR(s.ci95, 3.182 * std::sqrt(5.0 / 3.0) / 2.0, 1e-12);
}

TEST(PairedBootstrap, AConstantDifferenceHasNoSpread) {
  const std::vector<double> b{1.0, 5.0, 2.0, 8.0, 3.0};
  std::vector<double> a = b;
  for (auto& x : a) x += 0.25;
  const auto d = paired_bootstrap(a, b, 500);
  EXPECT_EQ(d.pairs, 5);
  EXPECT_NEAR(d.mean, 0.25, 1e-12);
  EXPECT_NEAR(d.low, 0.25, 1e-12);
  EXPECT_NEAR(d.high, 0.25, 1e-12);
  EXPECT_TRUE(d.shown());
  EXPECT_FALSE(paired_bootstrap(b, b, 500).shown());  // a difference of 0 is not shown
}

TEST(PairedBootstrap, PairingRemovesTheSpreadTheEpisodesShare) {
  // Episodes differ a lot (sd 5), the policies by 0.3 with a small noise (sd 0.2): the unpaired intervals of the two
  // means overlap, the paired interval of the difference excludes 0 and holds 0.3.
  Normal z(11);
  const auto episode = draws(z, 60, 10.0, 5.0);
  std::vector<double> a(60), b(60);
  for (size_t i = 0; i < 60; ++i) a[i] = episode[i] + 0.3 + 0.2 * z(), b[i] = episode[i];
  const Stat sa = stat_of(a), sb = stat_of(b);
  EXPECT_GT(sb.mean + sb.ci95, sa.mean - sa.ci95);  // unpaired: not told apart
  const auto d = paired_bootstrap(a, b, 4000, 1);
  EXPECT_TRUE(d.shown());
  EXPECT_LT(d.low, 0.3);
  EXPECT_GT(d.high, 0.3);
  EXPECT_LT(d.high - d.low, 0.2);
  // The same arguments give the same interval; another seed another one, close to it.
  const auto again = paired_bootstrap(a, b, 4000, 1), other = paired_bootstrap(a, b, 4000, 2);
  EXPECT_EQ(d.low, again.low);
  EXPECT_EQ(d.high, again.high);
  EXPECT_NE(d.low, other.low);
  EXPECT_NEAR(d.low, other.low, 0.02);
}

TEST(PairedBootstrap, CoversAKnownMeanAboutNinetyFivePercentOfTheTime) {
  // 400 data sets of 40 pairs with differences ~ N(0.3, 1): the percentile interval holds 0.3 in about 95 % of them
  // (a little less at n = 40; the standard error of the share is 0.011).
  Normal z(5);
  int covered = 0;
  const int sets = 400;
  for (int s = 0; s < sets; ++s) {
    const auto a = draws(z, 40, 0.3, 1.0);
    const std::vector<double> b(40, 0.0);
    const auto d = paired_bootstrap(a, b, 2000, static_cast<uint64_t>(s));
    covered += d.low <= 0.3 && 0.3 <= d.high;
  }
  const double share = static_cast<double>(covered) / sets;
  EXPECT_GT(share, 0.91) << share;
  EXPECT_LT(share, 0.98) << share;
}

TEST(PairedBootstrap, OnManyPairsItAgreesWithStudentsT) {
  Normal z(8);
  const auto a = draws(z, 800, 1.0, 2.0);
  const std::vector<double> b(800, 0.5);
  const auto d = paired_bootstrap(a, b, 10000, 3);
  std::vector<double> diff(800);
  for (size_t i = 0; i < 800; ++i) diff[i] = a[i] - b[i];
  const Stat t = stat_of(diff);
  EXPECT_NEAR(d.mean, t.mean, 1e-12);
  EXPECT_NEAR(d.low, t.mean - t.ci95, 0.1 * t.ci95);
  EXPECT_NEAR(d.high, t.mean + t.ci95, 0.1 * t.ci95);
}

TEST(PairedBootstrap, ClustersAddTheSpreadBetweenRuns) {
  // Five runs (seeds) of 40 episodes; each run's difference is shifted by its own offset (sd 0.5): resampling the
  // episodes alone ignores that spread, the two-stage draw holds it and is wider.
  Normal z(21);
  std::vector<double> a, b;
  std::vector<int64_t> run;
  for (int64_t r = 0; r < 5; ++r) {
    const double offset = 0.5 * z();
    for (int i = 0; i < 40; ++i) a.push_back(0.2 + offset + 0.3 * z()), b.push_back(0.0), run.push_back(r);
  }
  const auto episodes_only = paired_bootstrap(a, b, 4000, 4);
  const auto by_run = paired_bootstrap(a, b, 4000, 4, run);
  EXPECT_DOUBLE_EQ(episodes_only.mean, by_run.mean);
  EXPECT_GT(by_run.high - by_run.low, 3.0 * (episodes_only.high - episodes_only.low));
}

TEST(PairedBootstrap, BadInputIsRefused) {
  EXPECT_THROW(paired_bootstrap({}, {}), Error);
  EXPECT_THROW(paired_bootstrap({1.0, 2.0}, {1.0}), Error);
  EXPECT_THROW(paired_bootstrap({1.0, 2.0}, {1.0, 2.0}, 100, 0, {1}), Error);
  EXPECT_THROW(paired_bootstrap({1.0}, {1.0}, 0), Error);
}

TEST(FrontArea, ByHand) {
  // Hull (0, .25) → (30, .7) → (50, .95), slopes .015 then .0125 (concave); (40, .6) lies below it and (60, .9) is
  // beaten by (50, .95). On [20, 60]: F(20) = .55; ∫ = 10 (.55 + .7) / 2 + 20 (.7 + .95) / 2 + 10 · .95 = 32.25.
  const std::vector<FrontPoint> points{{60, 0.9}, {30, 0.7}, {0, 0.25}, {40, 0.6}, {50, 0.95}};
  EXPECT_NEAR(front_area(points, 20, 60), 32.25 / 40, 1e-12);
  // Not concave: (10, .3) lies below the chord (0, .25)–(40, .9) of slope .01625, which a mixture attains.
  // On [0, 40]: the chord's mean, (.25 + .9) / 2.
  EXPECT_NEAR(front_area({{0, 0.25}, {10, 0.3}, {40, 0.9}}, 0, 40), 0.575, 1e-12);
  // Flat after the most accurate point: [50, 70] with the hull ending at 50 is .95.
  EXPECT_NEAR(front_area(points, 50, 70), 0.95, 1e-12);
  // A better team (every point more accurate) has a larger area; the order of the points does not matter.
  const std::vector<FrontPoint> better{{0, 0.25}, {30, 0.75}, {50, 0.96}};
  EXPECT_GT(front_area(better, 20, 60), front_area(points, 20, 60));
  EXPECT_DOUBLE_EQ(front_area({{50, 0.95}, {0, 0.25}, {30, 0.7}}, 20, 60), front_area(points, 20, 60));
}

TEST(FrontArea, BadInputIsRefused) {
  EXPECT_THROW(front_area({{10, 0.5}, {30, 0.9}}, 5, 40), Error);  // no team at 5 m or less
  EXPECT_THROW(front_area({{0, 0.25}, {30, 0.9}}, 40, 40), Error);
  EXPECT_THROW(front_area({{0, 0.25}, {30, std::nan("")}}, 0, 40), Error);
  EXPECT_THROW(front_area({}, 0, 40), Error);
}
