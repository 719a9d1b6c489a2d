// Policy interface helpers, the `random` and greedy `dqn` policies (docs/design.md#baselines).
#include "m2as/agents/policy.h"

#include <fmt/format.h>

#include <limits>

#include "m2as/core/error.h"

namespace m2as::agents {
namespace {

std::string describe(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  return fmt::format("{} [{}]", c10::toString(t.scalar_type()), fmt::join(t.sizes(), ", "));
}

}  // namespace

void check_policy_input(const PolicyInput& in, int64_t num_actions) {
  const bool shapes = in.state.defined() && in.head.defined() && in.mask.defined() && in.state.dim() == 2 &&
                      in.state.is_floating_point() && in.head.dim() == 1 && in.head.scalar_type() == torch::kLong &&
                      in.mask.dim() == 2 && in.mask.scalar_type() == torch::kBool &&
                      in.head.size(0) == in.state.size(0) && in.mask.size(0) == in.state.size(0) &&
                      (num_actions <= 0 || in.mask.size(1) == num_actions);
  if (!shapes)
    throw Error(fmt::format(
        "policy input: expected state float [B, S], head int64 [B], mask bool [B, {}]; got "
        "state {}, head {}, mask {}",
        num_actions > 0 ? std::to_string(num_actions) : "A", describe(in.state), describe(in.head), describe(in.mask)));
  if (in.state.size(0) == 0) return;
  auto none = in.mask.any(1).logical_not();
  if (none.any().item<bool>())
    throw Error(fmt::format("policy input: row {} has no valid action (its mask is all false)",
                            none.nonzero()[0][0].item<int64_t>()));
}

torch::Tensor masked_argmax(const torch::Tensor& q, const torch::Tensor& mask) {
  return q.masked_fill(mask.logical_not(), -std::numeric_limits<float>::infinity()).argmax(1);
}

torch::Tensor uniform_valid_actions(const torch::Tensor& mask, at::Generator gen) {
  // The argmax of i.i.d. U[0, 1) keys over the valid entries is uniform among them; invalid
  // entries get −1 and never win while a row has a valid entry.
  auto keys = at::rand(mask.sizes(), gen, torch::kFloat);
  return keys.masked_fill(mask.logical_not(), -1.0).argmax(1);
}

RandomPolicy::RandomPolicy(uint64_t seed) : gen_(at::make_generator<at::CPUGeneratorImpl>(seed)) {}

torch::Tensor RandomPolicy::act(const Decision& decision) {
  check_policy_input(decision.input);
  return uniform_valid_actions(decision.input.mask, gen_);
}

DQNPolicy::DQNPolicy(torch_modules::MultiHeadDQN network) : network_(std::move(network)) {}

torch::Tensor DQNPolicy::act(const PolicyInput& input) {
  check_policy_input(input, network_->options().num_actions());
  torch::NoGradGuard no_grad;
  return masked_argmax(network_->forward(input.state, input.head), input.mask);
}

}  // namespace m2as::agents
