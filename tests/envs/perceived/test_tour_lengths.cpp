// Tests of envs/perceived/src/tour_lengths.cpp, the route lengths the `tour` baseline acts on
// (docs/design.md#baselines): every candidate's route against the best of every order on the world's own path distances
// and stops, and the zeros of idle rows.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/envs/perceived/perceived_env.h"

using namespace m2as;
using namespace m2as::envs;
using m2as::testing::env_vae;
using m2as::testing::small_env_options;

namespace {

// The shortest route from `from` to `first` and then through every other PoI of `open`, by trying every order. A leg
// from PoI a starts where the robot stops at a: coming from the robot, its stop from `from`; coming from PoI p, its
// stop from p's stop from `from`.
double best_route(const World& w, const Eigen::Vector2d& from, int first, std::vector<int> open) {
  open.erase(std::find(open.begin(), open.end(), first));
  std::sort(open.begin(), open.end());
  const auto stop = [&](int n) { return approach_pose(w, from, n)->position; };
  double best = std::numeric_limits<double>::infinity();
  do {
    double length = *normalised_path_distance(w, from, first) + *normalised_path_distance(w, stop(first), open[0]);
    for (size_t i = 1; i < open.size(); ++i) {
      const int before = i == 1 ? first : open[i - 2];
      const Eigen::Vector2d at = approach_pose(w, stop(before), open[i - 1])->position;
      length += *normalised_path_distance(w, at, open[i]);
    }
    best = std::min(best, length);
  } while (std::next_permutation(open.begin(), open.end()));
  return best;
}

}  // namespace

TEST(TourLengths, EachCandidatesRouteIsTheBestOfEveryOrder) {
  PerceivedEnv env(small_env_options(6), env_vae(), 1);
  env.reset(0, 21);
  const int K = env.num_robots();
  // Every robot observes its nearest PoI (a NOP would make it idle), so each modality has 5 left.
  env.step(torch::zeros({K}, torch::kLong));
  const auto tour = env.tour_lengths();
  const auto& b = env.batch();
  ASSERT_EQ(tour.sizes(), (c10::IntArrayRef{K, env.num_candidates()}));
  for (int k = 0; k < K; ++k) {
    const World& w = env.world(0);
    std::vector<int> open;
    for (int n = 0; n < env.num_objects(); ++n)
      if (!(env.visits(0)[n] & (int64_t{1} << env.head_of(k)))) open.push_back(n);
    EXPECT_EQ(open.size(), 5u);
    for (int i = 0; i < env.num_candidates(); ++i) {
      const int n = static_cast<int>(b.candidate_object[k][i].item<int64_t>());
      ASSERT_GE(n, 0);
      const double expected = best_route(w, w.robots[k].pose.position, n, open);
      EXPECT_NEAR(tour[k][i].item<float>(), expected, 1e-5) << "robot " << k << " slot " << i;
      EXPECT_GT(tour[k][i].item<float>(), b.candidate_distance[k][i].item<float>());
    }
  }
}

TEST(TourLengths, IdleRobotsAndPaddingAreZero) {
  PerceivedEnv env(small_env_options(2), env_vae(), 1);  // 2 PoIs: slots 2 and 3 are padding
  env.reset(0, 5);
  auto tour = env.tour_lengths();
  EXPECT_TRUE((tour.slice(1, 2) == 0).all().item<bool>());
  EXPECT_TRUE((tour.slice(1, 0, 2) > 0).all().item<bool>());
  // Play until the episode ends: nobody decides, every entry is 0.
  while (!env.done(0)) env.step(torch::zeros({env.num_robots()}, torch::kLong));
  EXPECT_TRUE((env.tour_lengths() == 0).all().item<bool>());
}

// The legs the `lookahead` baseline plans on: from where each robot stops at candidate i (coming from where it is) to
// candidate j, by the world's own distances; zeros on the diagonal, for padding and after NOP.
TEST(CandidateLegs, FromEachCandidatesStopToEveryOtherCandidate) {
  PerceivedEnv env(small_env_options(5), env_vae(), 1);
  env.reset(0, 21);
  for (int t = 0; t < 2; ++t) {
    const auto legs = env.candidate_legs();
    const auto& b = env.batch();
    const auto& w = env.world(0);
    ASSERT_EQ(legs.sizes(), (std::vector<int64_t>{3, 4, 4}));
    int checked = 0;
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
          const int64_t a = b.candidate_object[k][i].item<int64_t>(), c = b.candidate_object[k][j].item<int64_t>();
          const float got = legs[k][i][j].item<float>();
          if (a < 0 || c < 0 || i == j || !b.active[k].item<bool>()) {
            EXPECT_EQ(got, 0.f) << k << " " << i << " " << j;
            continue;
          }
          const auto stop = approach_pose(w, w.robots[k].pose.position, static_cast<int>(a))->position;
          EXPECT_NEAR(got, *normalised_path_distance(w, stop, static_cast<int>(c)), 1e-6);
          ++checked;
        }
    EXPECT_GT(checked, 0);
    env.step(torch::tensor({0, 4, 0}, torch::kLong));  // the lidar stops: its rows are zero from now on
  }
  EXPECT_TRUE(env.candidate_legs()[1].eq(0).all().item<bool>());
}
