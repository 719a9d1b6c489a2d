// n-step returns for the replay of docs/design.md#replay (Sutton & Barto §7.1; as in Rainbow, Hessel et al.
// 2018): one accumulator per stream of consecutive transitions (one robot in one environment)
// turns 1-step transitions (s_t, a_t, r_t, s_{t+1}) into n-step ones
// (s_t, a_t, R = Σ_{k<n} γ^k r_{t+k}, s_{t+n}, done, γ^n). At the end of an episode the
// remaining transitions are flushed with the steps they have (R over m < n rewards, γ^m).
#pragma once

#include <deque>

#include "m2as/agents/replay.h"
#include "m2as/agents/transitions.h"

namespace m2as::agents {

class NStepAccumulator {
 public:
  /// n >= 1 and γ in [0, 1]; n = 1 passes transitions through with discount γ.
  NStepAccumulator(int64_t n, double gamma);
  /// n = options.n_step(), γ = options.gamma().
  explicit NStepAccumulator(const ReplayOptions& options) : NStepAccumulator(options.n_step(), options.gamma()) {}

  /// Adds the stream's next 1-step transitions (one or more consecutive rows of one stream;
  /// `discount` is ignored). Returns the transitions completed by them: the n-step transition
  /// of the oldest pending step once n steps are pending, and every pending one (with done = 1)
  /// when a row has done = 1. An empty batch when none is complete.
  Transitions push(const Transitions& steps);

  /// Ends the stream's episode without a terminal (e.g. a step limit): returns every pending
  /// step as an m-step transition bootstrapping from the last next state (done as stored).
  Transitions flush();

  /// Steps not yet returned.
  int64_t pending() const { return static_cast<int64_t>(steps_.size()); }
  int64_t n() const { return n_; }
  double gamma() const { return gamma_; }

 private:
  struct Step {
    torch::Tensor state, head, action;  // one row each
    double reward;
    torch::Tensor candidate_reward = {}, candidate_valid = {};           // one row each, when the steps carry them
    torch::Tensor obs = {}, curiosity_action = {}, curiosity_mask = {};  // the curiosity window's first step
  };
  // The m-step transition from pending step i (m = pending() - i) to the newest next state.
  Transitions emit(size_t first, size_t count) const;

  int64_t n_;
  double gamma_;
  std::deque<Step> steps_;
  torch::Tensor next_state_, next_mask_;  // of the newest pushed step, one row
  torch::Tensor next_obs_;                // its curiosity observation o_{t+1}, [1, X] (when the steps carry one)
  double done_ = 0;
};

}  // namespace m2as::agents
