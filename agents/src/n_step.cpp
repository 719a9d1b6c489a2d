// n-step returns (docs/design.md#replay): R = Σ_{k<n} γ^k r_{t+k}, bootstrap γ^n from s_{t+n}, flush at the end.
#include "m2as/agents/n_step.h"

#include <fmt/format.h>

#include <cmath>

#include "m2as/core/error.h"

namespace m2as::agents {

NStepAccumulator::NStepAccumulator(int64_t n, double gamma) : n_(n), gamma_(gamma) {
  if (n < 1) throw Error(fmt::format("n-step returns: n must be >= 1, got {}", n));
  if (!(gamma >= 0 && gamma <= 1)) throw Error(fmt::format("n-step returns: gamma must be in [0, 1], got {}", gamma));
}

Transitions NStepAccumulator::emit(size_t first, size_t count) const {
  const size_t total = steps_.size();
  std::vector<torch::Tensor> state, head, action;
  std::vector<float> reward, discount;
  for (size_t i = first; i < first + count; ++i) {
    double r = 0, g = 1;
    for (size_t k = i; k < total; ++k, g *= gamma_) r += g * steps_[k].reward;
    state.push_back(steps_[i].state);
    head.push_back(steps_[i].head);
    action.push_back(steps_[i].action);
    reward.push_back(static_cast<float>(r));
    discount.push_back(static_cast<float>(std::pow(gamma_, static_cast<double>(total - i))));
  }
  const auto c = static_cast<int64_t>(count);
  Transitions out{torch::cat(state, 0),
                  torch::cat(head, 0),
                  torch::cat(action, 0),
                  torch::tensor(reward),
                  next_state_.expand({c, -1}).clone(),
                  next_mask_.expand({c, -1}).clone(),
                  torch::full({c}, done_),
                  torch::tensor(discount)};
  if (steps_[first].candidate_reward.defined()) {  // each emitted row keeps its own first step's
    std::vector<torch::Tensor> r, v;
    for (size_t i = first; i < first + count; ++i) {
      r.push_back(steps_[i].candidate_reward);
      v.push_back(steps_[i].candidate_valid);
    }
    out.candidate_reward = torch::cat(r, 0);
    out.candidate_valid = torch::cat(v, 0);
  }
  if (steps_[first].obs.defined()) {  // row i's window: the observations of steps i … total − 1 and the newest next one
    const int64_t X = next_obs_.size(1), A = steps_[first].curiosity_mask.size(2);
    out.curiosity_obs = torch::zeros({c, n_ + 1, X});
    out.curiosity_action = torch::full({c, n_}, -1, torch::kLong);
    out.curiosity_mask = torch::zeros({c, n_, A}, torch::kBool);
    // The steps from `first` on, once: row i's window is their part from step i.
    std::vector<torch::Tensor> obs, action, mask;
    for (size_t k = first; k < total; ++k) {
      obs.push_back(steps_[k].obs);
      action.push_back(steps_[k].curiosity_action.view({1}));
      mask.push_back(steps_[k].curiosity_mask.view({1, A}));
    }
    obs.push_back(next_obs_);
    const auto all_obs = torch::cat(obs, 0), all_action = torch::cat(action, 0), all_mask = torch::cat(mask, 0);
    for (size_t i = first; i < first + count; ++i) {
      const auto row = static_cast<int64_t>(i - first), m = static_cast<int64_t>(total - i);
      out.curiosity_obs[row].narrow(0, 0, m + 1).copy_(all_obs.narrow(0, row, m + 1));
      out.curiosity_action[row].narrow(0, 0, m).copy_(all_action.narrow(0, row, m));
      out.curiosity_mask[row].narrow(0, 0, m).copy_(all_mask.narrow(0, row, m));
    }
  }
  return out;
}

Transitions NStepAccumulator::push(const Transitions& steps) {
  const int64_t rows = steps.size();
  if (rows == 0) return {};
  auto reward = steps.reward.to(torch::kDouble).contiguous();
  auto done = steps.done.to(torch::kDouble).contiguous();
  if (reward.numel() != rows || done.numel() != rows)
    throw Error(
        fmt::format("n-step returns: reward and done need {} rows, got {} and {}", rows, reward.numel(), done.numel()));
  std::vector<Transitions> out;
  for (int64_t j = 0; j < rows; ++j) {
    steps_.push_back({steps.state.narrow(0, j, 1).clone(), steps.head.narrow(0, j, 1).clone(),
                      steps.action.narrow(0, j, 1).clone(), reward.data_ptr<double>()[j]});
    if (steps.candidate_reward.defined()) {
      steps_.back().candidate_reward = steps.candidate_reward.narrow(0, j, 1).clone();
      steps_.back().candidate_valid = steps.candidate_valid.narrow(0, j, 1).clone();
    }
    if (steps.curiosity_obs.defined()) {
      if (steps.curiosity_obs.size(1) != 2 || steps.curiosity_action.size(1) != 1)
        throw Error("n-step returns: the steps' curiosity windows must be 1-step ([rows, 2, X] observations)");
      auto& back = steps_.back();
      back.obs = steps.curiosity_obs.select(1, 0).narrow(0, j, 1).clone();
      back.curiosity_action = steps.curiosity_action.narrow(0, j, 1).clone();
      back.curiosity_mask = steps.curiosity_mask.narrow(0, j, 1).clone();
      next_obs_ = steps.curiosity_obs.select(1, 1).narrow(0, j, 1).clone();
    }
    next_state_ = steps.next_state.narrow(0, j, 1).clone();
    next_mask_ = steps.next_mask.narrow(0, j, 1).to(torch::kBool).clone();
    done_ = done.data_ptr<double>()[j] > 0.5 ? 1.0 : 0.0;
    if (done_ > 0) {
      out.push_back(flush());
    } else if (pending() == n_) {
      out.push_back(emit(0, 1));
      steps_.pop_front();
    }
  }
  return cat(out);
}

Transitions NStepAccumulator::flush() {
  if (steps_.empty()) return {};
  auto out = emit(0, steps_.size());
  steps_.clear();
  return out;
}

}  // namespace m2as::agents
