// The route lengths of the `tour` baseline (PerceivedEnv::tour_lengths; docs/design.md#baselines).
#include <algorithm>
#include <limits>

#include <fmt/format.h>

#include "m2as/core/error.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/envs/world/tour.h"

namespace m2as::envs {

torch::Tensor PerceivedEnv::tour_lengths() const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int E = num_envs(), K = num_robots_;
  auto out = torch::zeros({E * K, options_.candidates()});
  auto o = out.accessor<float, 2>();
  for (int e = 0; e < E; ++e) {
    const auto& s = envs_[e];
    if (s.done) continue;
    for (int k = 0; k < K; ++k) {
      if (!s.active[k]) continue;
      // Place 0: the robot; place 1 + j: the j-th PoI its modality has left.
      const int64_t bit = int64_t{1} << heads_[k];
      const Eigen::Vector2d from = s.world.robots[k].pose.position;
      std::vector<int> open;
      std::vector<Eigen::Vector2d> stop;  // where the robot stops at each, coming from where it is
      for (int n = 0; n < s.world.num_objects(); ++n) {
        if (s.visits[n] & bit) continue;
        const auto at = approach_pose(s.world, from, n);
        if (!at) continue;  // unreachable from here: never a candidate either (update_candidates)
        open.push_back(n);
        stop.push_back(at->position);
      }
      // A leg a → b starts where the robot stops at a: exactly `stop` when a is reached from the robot, and when a is
      // reached from PoI p, where it stops at a coming from p's `stop` (exact for the first three legs).
      const int P = static_cast<int>(open.size());
      LegLengths legs(P + 1);
      for (int a = 0; a < P; ++a)
        for (int b = 0; b < P; ++b) {
          if (b == a) continue;
          legs(0, a + 1, b + 1) = normalised_path_distance(s.world, stop[a], open[b]).value_or(kInf);
          const auto via = approach_pose(s.world, stop[b], open[a]);  // at a, coming from b
          if (!via) continue;
          for (int c = 0; c < P; ++c)
            if (c != a)
              legs(b + 1, a + 1, c + 1) = normalised_path_distance(s.world, via->position, open[c]).value_or(kInf);
        }
      for (size_t i = 0; i < s.candidates[k].size(); ++i) {
        const int a = static_cast<int>(std::find(open.begin(), open.end(), s.candidates[k][i]) - open.begin());
        if (a == P)
          throw Error(fmt::format("perceived environment: candidate {} of robot {} is not among its open PoIs",
                                  s.candidates[k][i], k));
        std::vector<int> rest;
        for (int b = 0; b < P; ++b)
          if (b != a) rest.push_back(b + 1);
        const double first = normalised_path_distance(s.world, from, open[a]).value_or(kInf);
        o[e * K + k][static_cast<int64_t>(i)] =
            static_cast<float>(first + shortest_path_through(legs, 0, a + 1, rest).length);
      }
    }
  }
  return out;
}

}  // namespace m2as::envs

namespace m2as::envs {

void PerceivedEnv::robot_legs(int e, int k, float* out) const {
  const auto& s = envs_[e];
  const int I = options_.candidates();
  const Eigen::Vector2d from = s.world.robots[k].pose.position;
  const auto& cand = s.candidates[k];
  for (size_t i = 0; i < cand.size(); ++i) {
    const auto at = approach_pose(s.world, from, cand[i]);
    if (!at) throw Error(fmt::format("perceived environment: candidate {} of robot {} is unreachable", cand[i], k));
    for (size_t j = 0; j < cand.size(); ++j)
      if (j != i)
        out[i * I + j] = static_cast<float>(
            normalised_path_distance(s.world, at->position, cand[j]).value_or(std::numeric_limits<double>::infinity()));
  }
}

torch::Tensor PerceivedEnv::candidate_legs() const {
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  auto out = torch::zeros({E * K, I, I});
  float* o = out.data_ptr<float>();
  for (int e = 0; e < E; ++e) {
    if (envs_[e].done) continue;
    for (int k = 0; k < K; ++k)
      if (envs_[e].active[k]) robot_legs(e, k, o + static_cast<int64_t>(e * K + k) * I * I);
  }
  return out;
}

}  // namespace m2as::envs
