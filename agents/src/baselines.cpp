// Baselines of docs/design.md#baselines.
#include "m2as/agents/baselines.h"

#include <fmt/format.h>

#include <functional>
#include <limits>
#include <vector>

#include "m2as/core/error.h"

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

const torch::Tensor& need(const torch::Tensor& t, const char* field, const std::string& policy) {
  if (!t.defined())
    throw Error("policy '" + policy + "' needs " + field + " (the rollout fills what needs() asks for)");
  return t;
}

const PrivilegedInfo& privileged(const Decision& d, const std::string& policy) {
  if (!d.privileged) throw Error("policy '" + policy + "' needs the privileged information (PrivilegedInfo)");
  return *d.privileged;
}

int64_t num_candidates(const PolicyInput& in) { return in.mask.size(1) - 1; }

}  // namespace

torch::Tensor NearestPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const auto& visits = need(d.candidates.visits, "CandidateInfo::visits", name());
  const int64_t I = num_candidates(d.input);
  return first_true_or(d.input.mask.slice(1, 0, I) & visits.eq(0), I);
}

torch::Tensor StopPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const int64_t I = num_candidates(d.input);
  return torch::full({d.input.mask.size(0)}, I, torch::kLong);
}

torch::Tensor SweepPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const int64_t I = num_candidates(d.input);
  return first_true_or(d.input.mask.slice(1, 0, I), I);
}

torch::Tensor TourPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const auto& tour = need(d.candidates.tour, "CandidateInfo::tour", name());
  const int64_t I = num_candidates(d.input);
  auto valid = d.input.mask.slice(1, 0, I);
  auto length =
      torch::where(valid, tour.to(torch::kFloat), torch::full_like(tour, std::numeric_limits<float>::infinity()));
  auto best = std::get<1>(length.min(1));
  return torch::where(valid.any(1), best, torch::full_like(best, I));
}

torch::Tensor ClairvoyantPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const auto& needed = need(privileged(d, name()).needed, "PrivilegedInfo::needed", name());
  const int64_t I = num_candidates(d.input);
  return first_true_or(d.input.mask.slice(1, 0, I) & needed, I);
}

torch::Tensor OraclePolicy::choose(const Decision& d, const torch::Tensor& expected) const {
  const int64_t I = num_candidates(d.input);
  auto valid = d.input.mask.slice(1, 0, I);
  auto gain = expected.to(torch::kFloat);
  const float neg = -std::numeric_limits<float>::infinity();
  if (paying_) {
    const auto& distance = need(d.candidates.distance, "CandidateInfo::distance", name());
    auto reward = reward_scale_ * gain - travel_cost_ * distance.to(torch::kFloat);
    auto [best_reward, best] = torch::where(valid, reward, torch::full_like(reward, neg)).max(1);
    return torch::where(best_reward > 0, best, torch::full_like(best, I));
  }
  auto score = gain;
  if (travel_cost_ > 0)
    score = gain - travel_cost_ * need(d.candidates.distance, "CandidateInfo::distance", name()).to(torch::kFloat);
  auto best = std::get<1>(torch::where(valid, score, torch::full_like(score, neg)).max(1));
  auto best_gain = torch::where(valid, gain, torch::full_like(gain, neg)).amax(1);
  return torch::where(best_gain > threshold_, best, torch::full_like(best, I));
}

torch::Tensor OraclePolicy::act(const Decision& d) {
  check_policy_input(d.input);
  return choose(d, need(privileged(d, name()).expected_gain, "PrivilegedInfo::expected_gain", name()));
}

torch::Tensor GreedyPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  return choose(d, need(d.candidates.belief_gain, "CandidateInfo::belief_gain", name()));
}

LookaheadPolicy::LookaheadPolicy(int depth, double reward_scale, double travel_cost)
    : depth_(depth), reward_scale_(reward_scale), travel_cost_(travel_cost) {
  if (depth < 1 || depth > 8) throw Error(fmt::format("lookahead: depth must be in [1, 8], got {}", depth));
}

torch::Tensor LookaheadPolicy::act(const Decision& d) {
  check_policy_input(d.input);
  const int64_t B = d.input.state.size(0), I = num_candidates(d.input);
  const auto gain =
      need(d.candidates.belief_gain, "CandidateInfo::belief_gain", name()).to(torch::kDouble).contiguous();
  const auto dist = need(d.candidates.distance, "CandidateInfo::distance", name()).to(torch::kDouble).contiguous();
  const auto legs = need(d.candidates.legs, "CandidateInfo::legs", name()).to(torch::kDouble).contiguous();
  const auto mask = d.input.mask.contiguous();
  auto g = gain.accessor<double, 2>();
  auto D = dist.accessor<double, 2>();
  auto L = legs.accessor<double, 3>();
  auto m = mask.accessor<bool, 2>();
  auto out = torch::full({B}, I, torch::kLong);
  auto o = out.accessor<int64_t, 1>();
  std::vector<bool> used(static_cast<size_t>(I));
  for (int64_t b = 0; b < B; ++b) {
    double best = 0.0;  // a route must pay
    // Depth-first over the routes from the last PoI `at` with `value` so far and `left` PoIs to add.
    std::function<void(int64_t, int64_t, double, int)> extend = [&](int64_t first, int64_t at, double value, int left) {
      if (value > best) best = value, o[b] = first;
      if (left == 0) return;
      for (int64_t j = 0; j < I; ++j) {
        if (!m[b][j] || used[j]) continue;
        used[j] = true;
        extend(first, j, value + reward_scale_ * g[b][j] - travel_cost_ * L[b][at][j], left - 1);
        used[j] = false;
      }
    };
    for (int64_t i = 0; i < I; ++i) {
      if (!m[b][i]) continue;
      used[i] = true;
      extend(i, i, reward_scale_ * g[b][i] - travel_cost_ * D[b][i], depth_ - 1);
      used[i] = false;
    }
  }
  return out;
}

}  // namespace m2as::agents
