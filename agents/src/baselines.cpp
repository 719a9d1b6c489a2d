// Baselines of SPEC §7.
#include "m2as/agents/baselines.h"

#include "m2as/error.h"

namespace m2as::agents {
namespace {

// Index of the first true entry of each row of `ok` [B, I], or `fallback` where none.
torch::Tensor first_true_or(const torch::Tensor& ok, int64_t fallback) {
  const int64_t I = ok.size(1);
  auto idx = torch::arange(I, torch::kLong).expand_as(ok);
  auto key = torch::where(ok, idx, torch::full_like(idx, I));
  auto first = std::get<0>(key.min(1));
  return torch::where(first == I, torch::full_like(first, fallback), first);
}

void need(const torch::Tensor& t, const char* field, const std::string& policy) {
  if (!t.defined())
    throw Error("policy '" + policy + "' needs PolicyInput::" + field + " (the perceived environment fills it)");
}

}  // namespace

torch::Tensor NearestPolicy::act(const PolicyInput& input) {
  check_policy_input(input);
  need(input.candidate_visits, "candidate_visits", name());
  const int64_t I = input.mask.size(1) - 1;
  auto open = input.mask.slice(1, 0, I) & input.candidate_visits.eq(0);
  return first_true_or(open, I);
}

torch::Tensor SweepPolicy::act(const PolicyInput& input) {
  check_policy_input(input);
  const int64_t I = input.mask.size(1) - 1;
  return first_true_or(input.mask.slice(1, 0, I), I);
}

torch::Tensor ClairvoyantPolicy::act(const PolicyInput& input) {
  check_policy_input(input);
  need(input.candidate_needed, "candidate_needed", name());
  const int64_t I = input.mask.size(1) - 1;
  return first_true_or(input.mask.slice(1, 0, I) & input.candidate_needed, I);
}

torch::Tensor OraclePolicy::act(const PolicyInput& input) {
  check_policy_input(input);
  const auto& expected = on_belief_ ? input.belief_gain : input.expected_gain;
  need(expected, on_belief_ ? "belief_gain" : "expected_gain", name());
  const int64_t I = input.mask.size(1) - 1;
  auto valid = input.mask.slice(1, 0, I);
  auto gain = expected.to(torch::kFloat);
  auto score = gain;
  if (travel_cost_ > 0) {
    need(input.candidate_distance, "candidate_distance", name());
    score = gain - travel_cost_ * input.candidate_distance.to(torch::kFloat);
  }
  const float neg = -std::numeric_limits<float>::infinity();
  auto best = std::get<1>(torch::where(valid, score, torch::full_like(score, neg)).max(1));
  auto best_gain = torch::where(valid, gain, torch::full_like(gain, neg)).amax(1);
  return torch::where(best_gain > threshold_, best, torch::full_like(best, I));
}

}  // namespace m2as::agents
