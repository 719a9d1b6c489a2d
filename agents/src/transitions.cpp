// Row selection and concatenation of transition batches (docs/design.md#dqn).
#include "m2as/agents/transitions.h"

namespace m2as::agents {

Transitions Transitions::index_select(const torch::Tensor& index) const {
  auto sel = [&](const torch::Tensor& t) { return t.defined() ? t.index_select(0, index) : t; };
  return {sel(state),
          sel(head),
          sel(action),
          sel(reward),
          sel(next_state),
          sel(next_mask),
          sel(done),
          sel(discount),
          sel(candidate_reward),
          sel(candidate_valid),
          sel(curiosity_obs),
          sel(curiosity_action),
          sel(curiosity_mask)};
}

Transitions cat(const std::vector<Transitions>& parts) {
  std::vector<const Transitions*> used;
  for (const auto& p : parts)
    if (p.size() > 0) used.push_back(&p);
  if (used.empty()) return {};
  if (used.size() == 1) return *used[0];
  auto join = [&](torch::Tensor Transitions::*f) {
    std::vector<torch::Tensor> ts;
    for (auto* p : used) {
      if (!(p->*f).defined()) return torch::Tensor();
      ts.push_back(p->*f);
    }
    return torch::cat(ts, 0);
  };
  return {join(&Transitions::state),
          join(&Transitions::head),
          join(&Transitions::action),
          join(&Transitions::reward),
          join(&Transitions::next_state),
          join(&Transitions::next_mask),
          join(&Transitions::done),
          join(&Transitions::discount),
          join(&Transitions::candidate_reward),
          join(&Transitions::candidate_valid),
          join(&Transitions::curiosity_obs),
          join(&Transitions::curiosity_action),
          join(&Transitions::curiosity_mask)};
}

}  // namespace m2as::agents
