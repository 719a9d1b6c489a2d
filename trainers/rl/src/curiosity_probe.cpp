// The fixed probe of first observations on which boredom is read (docs/design.md#curiosity).
#include "m2as/trainers/rl/curiosity_probe.h"

#include <set>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"

namespace m2as::trainers {

torch::Tensor CuriosityObservations::window(const envs::PerceivedEnv& env, const RolloutStep& s,
                                            const torch::Tensor& next_state) {
  if (input_ == CuriosityInput::kState) return torch::stack({s.decision.input.state, next_state}, 1);
  if (!last_reading_.defined() || s.step == 1)
    last_reading_ = torch::zeros({static_cast<int64_t>(env.num_envs()) * env.num_robots(), env.reading_width()});
  const auto before = last_reading_.index_select(0, s.rows);
  const auto observed = s.actions != env.num_actions() - 1;
  const auto after = torch::where(observed.unsqueeze(1), s.result.readings.index_select(0, s.rows), before);
  last_reading_.index_copy_(0, s.rows, after);
  return torch::stack({before, after}, 1);
}

namespace {

// Keeps the step's first observations of a PoI: robots act in index order, so a robot's observation is the first
// when no robot before it (in this step or an earlier one) observed that PoI.
class FirstObservations : public RolloutObserver {
 public:
  explicit FirstObservations(CuriosityInput input) : observations_(input) {}
  void on_reset(const envs::PerceivedEnv& env, int /*used*/) override { seen_.assign(env.num_envs(), {}); }
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    const int K = env.num_robots();
    const auto next_state = env.batch().state.index_select(0, s.rows);
    const auto window = observations_.window(env, s, next_state);
    std::vector<int64_t> keep;
    const auto rows = s.rows.accessor<int64_t, 1>();
    std::vector<int> order(rows.size(0));
    for (int64_t j = 0; j < rows.size(0); ++j) order[j] = static_cast<int>(j);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return rows[a] < rows[b]; });  // world, then robot
    for (int j : order) {
      const int e = static_cast<int>(rows[j] / K), k = static_cast<int>(rows[j] % K);
      const int object = env.last_events(e)[k].object;
      if (object >= 0 && seen_[e].insert(object).second) keep.push_back(j);
    }
    if (keep.empty()) return;
    const auto at = torch::tensor(keep);
    agents::Transitions t;
    t.head = s.decision.input.head.index_select(0, at);
    t.curiosity_obs = window.index_select(0, at);
    t.curiosity_action = s.actions.index_select(0, at).unsqueeze(1);
    t.curiosity_mask = s.decision.input.mask.index_select(0, at).unsqueeze(1);
    t.state = t.curiosity_obs.select(1, 0);  // sizes the rows (Transitions::size)
    parts_.push_back(t);
    information_.push_back(s.result.class_information.index_select(0, s.rows.index_select(0, at)));
  }
  agents::Transitions windows() const { return agents::cat(parts_); }
  double mean_information() const {
    return information_.empty() ? 0.0 : torch::cat(information_).to(torch::kDouble).mean().item<double>();
  }

 private:
  CuriosityObservations observations_;
  std::vector<std::set<int>> seen_;
  std::vector<agents::Transitions> parts_;
  std::vector<torch::Tensor> information_;
};

}  // namespace

CuriosityProbeSet CuriosityProbeSet::collect(envs::PerceivedEnv& env, const RLConfig& config,
                                             const std::vector<uint64_t>& seeds) {
  auto nearest = agents::make_policy("nearest", agents::PolicyContext().seed(config.seed));
  FirstObservations first(config.curiosity.input());
  for (size_t i = 0; i < seeds.size(); i += static_cast<size_t>(env.num_envs())) {
    const int used = static_cast<int>(std::min(seeds.size() - i, static_cast<size_t>(env.num_envs())));
    std::vector<uint64_t> chunk(seeds.begin() + static_cast<std::ptrdiff_t>(i),
                                seeds.begin() + static_cast<std::ptrdiff_t>(i + used));
    chunk.resize(env.num_envs(), chunk.back());
    play(env, *nearest, chunk, used, {&first});
  }
  CuriosityProbeSet out;
  out.windows_ = first.windows();
  out.class_information_ = first.mean_information();
  if (out.windows_.size() == 0) throw Error("train: the curiosity probe found no first observations");
  return out;
}

CuriosityProbe CuriosityProbeSet::measure(agents::Curiosity& curiosity) const {
  CuriosityProbe p;
  p.icm_reward = curiosity.step_rewards(windows_).mean().item<double>();
  p.class_information = class_information_;
  return p;
}

}  // namespace m2as::trainers
