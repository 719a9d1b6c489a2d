// Team rows for value decomposition (docs/design.md#vdn).
#include "m2as/agents/joint_transitions.h"

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::agents {

torch::Tensor encode_team(const torch::Tensor& values, int64_t base) {
  const int64_t K = values.size(1);
  auto powers = torch::ones({K}, torch::kLong);
  for (int64_t k = 1; k < K; ++k) powers[k] = powers[k - 1].item<int64_t>() * base;
  return ((values + 1) * powers.unsqueeze(0)).sum(1);
}

torch::Tensor decode_team(const torch::Tensor& codes, int64_t robots, int64_t base) {
  std::vector<torch::Tensor> out;
  auto rest = codes.to(torch::kLong);
  for (int64_t k = 0; k < robots; ++k) {
    out.push_back(torch::remainder(rest, base) - 1);
    rest = torch::div(rest, base, "floor");
  }
  return torch::stack(out, 1);
}

Transitions join_team(const Transitions& t, const torch::Tensor& rows, int64_t robots, int64_t num_heads,
                      const torch::Tensor& world_done_of_row, torch::Tensor* worlds_out) {
  const int64_t n = t.size(), K = robots;
  if (n == 0) return {};
  if (t.candidate_reward.defined()) throw Error("team transitions: the reward head's candidate rewards are per robot");
  const int64_t S = t.state.size(1), A = t.next_mask.size(1);
  const auto world = torch::div(rows, K, "floor"), robot = torch::remainder(rows, K);
  if (n > 1 && (world.slice(0, 1) < world.slice(0, 0, n - 1)).any().item<bool>())
    throw Error("team transitions: the rows must be in world order");
  auto [worlds, inverse, counts] = torch::unique_consecutive(world, /*return_inverse=*/true, /*return_counts=*/true);
  const int64_t W = worlds.numel();
  Transitions j;
  j.state = torch::zeros({W, K, S});
  j.next_state = torch::zeros({W, K, S});
  j.next_mask = torch::zeros({W, K, A}, torch::kBool);
  auto head = torch::full({W, K}, -1, torch::kLong), action = torch::full({W, K}, -1, torch::kLong);
  j.state.index_put_({inverse, robot}, t.state);
  j.next_state.index_put_({inverse, robot}, t.next_state);
  j.next_mask.index_put_({inverse, robot}, t.next_mask);
  head.index_put_({inverse, robot}, t.head);
  action.index_put_({inverse, robot}, t.action);
  j.state = j.state.view({W, K * S});
  j.next_state = j.next_state.view({W, K * S});
  j.next_mask = j.next_mask.view({W, K * A});
  j.head = encode_team(head, num_heads + 1);
  j.action = encode_team(action, A + 1);
  // The first row of each world: its team reward and whether it ended.
  const auto first = counts.cumsum(0) - counts;
  j.reward = t.reward.index_select(0, first).to(torch::kFloat);
  j.done = world_done_of_row.index_select(0, first).to(torch::kFloat);
  if (worlds_out) *worlds_out = worlds;
  return j;
}

}  // namespace m2as::agents
