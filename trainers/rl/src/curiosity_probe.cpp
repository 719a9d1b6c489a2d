// The fixed probe of first observations on which boredom is read, and the probe of what the ICM's features and the
// M²VAE's means hold about an object's class (docs/design.md#curiosity).
#include "m2as/trainers/rl/curiosity_probe.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/vae/vae_evaluation.h"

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
// when no robot before it (in this step or an earlier one) observed that PoI. With decide_in_turn and the policy state
// as the observation, o_{t+1} is the state the robot decides on next, with its teammates' claims (as the Learner
// stores it): a window whose robot goes on waits for the next step.
class FirstObservations : public RolloutObserver {
 public:
  FirstObservations(CuriosityInput input, bool in_turn)
      : observations_(input), wait_(in_turn && input == CuriosityInput::kState) {}
  void on_reset(const envs::PerceivedEnv& env, int /*used*/) override {
    seen_.assign(env.num_envs(), {});
    pending_ = {};
  }
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    const int K = env.num_robots();
    if (pending_.size() > 0) {  // last step's windows of robots that went on: their next decision states
      const auto at = decision_positions(env, s.rows, pending_rows_);
      pending_.curiosity_obs.select(1, 1).copy_(s.decision.input.state.index_select(0, at));
      parts_.push_back(pending_);
      pending_ = {};
    }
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
    const auto kept_rows = s.rows.index_select(0, at);
    information_.push_back(s.result.class_information.index_select(0, kept_rows));
    if (!wait_) return parts_.push_back(t);
    const auto goes_on = s.result.robot_done.index_select(0, kept_rows).logical_not();
    const auto now = goes_on.logical_not().nonzero().flatten(), later = goes_on.nonzero().flatten();
    if (now.numel() > 0) parts_.push_back(t.index_select(now));
    if (later.numel() > 0) {
      pending_ = t.index_select(later);
      pending_.curiosity_obs = pending_.curiosity_obs.clone();
      pending_rows_ = kept_rows.index_select(0, later);
    }
  }
  agents::Transitions windows() const { return agents::cat(parts_); }
  double mean_information() const {
    return information_.empty() ? 0.0 : torch::cat(information_).to(torch::kDouble).mean().item<double>();
  }

 private:
  CuriosityObservations observations_;
  bool wait_;
  agents::Transitions pending_;
  torch::Tensor pending_rows_;
  std::vector<std::set<int>> seen_;
  std::vector<agents::Transitions> parts_;
  std::vector<torch::Tensor> information_;
};

}  // namespace

CuriosityProbeSet CuriosityProbeSet::collect(envs::PerceivedEnv& env, const RLConfig& config, uint64_t first_seed,
                                             int64_t episodes) {
  auto nearest = agents::make_policy("nearest", agents::PolicyContext().seed(config.seed));
  FirstObservations first(config.curiosity.input(), env.options().decide_in_turn());
  play_episodes(env, *nearest, episodes, first_seed, {&first});
  CuriosityProbeSet out;
  out.windows_ = first.windows();
  out.class_information_ = first.mean_information();
  if (out.windows_.size() == 0) throw Error("train: the curiosity probe found no first observations");
  return out;
}

CuriosityProbe CuriosityProbeSet::measure(agents::Curiosity& curiosity) const {
  CuriosityProbe p;
  p.icm_reward = curiosity.step_rewards(windows_).mean().item<double>();
  p.icm_reward_used = p.icm_reward * curiosity.reward_scale();
  p.class_information = class_information_;
  return p;
}

namespace {

// Per modality the ICM's φ and the single-modality encoder's μ of every row, and the joint encoder's μ, in chunks.
struct ProbeFeatures {
  std::vector<torch::Tensor> icm, vae;
  torch::Tensor fused;
};

ProbeFeatures probe_features(torch_modules::M2VAE& vae, torch_modules::ICM& icm, const data::Dataset& ds) {
  torch::NoGradGuard no_grad;
  const auto x = model_inputs(vae, ds);
  const int64_t M = vae->num_modalities(), N = ds.size(), X = icm->options().input_dim(), chunk = 4096;
  std::vector<std::vector<torch::Tensor>> phi(M), mu(M);
  std::vector<torch::Tensor> fused;
  for (int64_t b = 0; b < N; b += chunk) {
    const int64_t e = std::min(N, b + chunk);
    std::vector<torch::Tensor> xb;
    for (const auto& t : x) xb.push_back(t.slice(0, b, e));
    for (int64_t m = 0; m < M; ++m) {
      const auto padded = torch::zeros({e - b, X});
      padded.slice(1, 0, xb[m].size(1)).copy_(xb[m]);
      phi[m].push_back(icm->features(padded, torch::full({e - b}, m, torch::kLong)));
      mu[m].push_back(vae->encode(torch_modules::SubsetMask{1u << m}, xb).mu);
    }
    fused.push_back(vae->encode(torch_modules::SubsetMask{(1u << M) - 1}, xb).mu);
  }
  ProbeFeatures f;
  for (int64_t m = 0; m < M; ++m) f.icm.push_back(torch::cat(phi[m])), f.vae.push_back(torch::cat(mu[m]));
  f.fused = torch::cat(fused);
  return f;
}

double probe_accuracy(const torch::Tensor& train_x, const torch::Tensor& train_y, const torch::Tensor& test_x,
                      const torch::Tensor& test_y, int64_t classes) {
  torch_modules::GaussianNaiveBayes probe;
  probe.fit(train_x, train_y, classes);
  return probe.accuracy(test_x, test_y);
}

}  // namespace

EmbeddingProbe probe_embeddings(torch_modules::M2VAE& vae, torch_modules::ICM& icm, const data::Dataset& train,
                                const data::Dataset& test) {
  const int64_t M = vae->num_modalities();
  if (icm->options().num_heads() != M)
    throw Error(
        fmt::format("embedding probe: the ICM has {} heads, the M²VAE {} modalities (an ICM on readings has "
                    "one per modality)",
                    icm->options().num_heads(), M));
  for (const auto& name : vae->modality_names())
    if (train.dim(name) > icm->options().input_dim())
      throw Error(
          fmt::format("embedding probe: the ICM takes {} values, modality '{}' reads {} (not an ICM on "
                      "readings of this M²VAE)",
                      icm->options().input_dim(), name, train.dim(name)));
  const auto a = probe_features(vae, icm, train), b = probe_features(vae, icm, test);
  const int64_t C = std::max(train.labels.max().item<int64_t>(), test.labels.max().item<int64_t>()) + 1;
  EmbeddingProbe out;
  out.modalities = vae->modality_names();
  for (int64_t m = 0; m < M; ++m) {
    out.icm.push_back(probe_accuracy(a.icm[m], train.labels, b.icm[m], test.labels, C));
    out.vae.push_back(probe_accuracy(a.vae[m], train.labels, b.vae[m], test.labels, C));
  }
  out.icm_all = probe_accuracy(torch::cat(a.icm, 1), train.labels, torch::cat(b.icm, 1), test.labels, C);
  out.vae_all = probe_accuracy(torch::cat(a.vae, 1), train.labels, torch::cat(b.vae, 1), test.labels, C);
  out.vae_fused = probe_accuracy(a.fused, train.labels, b.fused, test.labels, C);
  return out;
}

}  // namespace m2as::trainers
