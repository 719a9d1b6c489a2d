// The perceived environment of docs/design.md#perceived-environment: episodes, the policy states (StateLayout), and
// joint steps with in-place fusion and the information-gain reward. The expected gains are in expected_gains.cpp.
#include "m2as/envs/perceived/perceived_env.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "episode_streams.h"
#include "m2as/core/error.h"
#include "m2as/core/random.h"

namespace m2as {
template <>
const EnumNames<envs::KlDirection>& enum_names<envs::KlDirection>() {
  static const EnumNames<envs::KlDirection> n{{envs::KlDirection::kForward, "forward"},
                                              {envs::KlDirection::kReverse, "reverse"}};
  return n;
}
template <>
const EnumNames<envs::GainEstimate>& enum_names<envs::GainEstimate>() {
  static const EnumNames<envs::GainEstimate> n{{envs::GainEstimate::kPrivileged, "privileged"},
                                               {envs::GainEstimate::kBelief, "belief"}};
  return n;
}
template <>
const EnumNames<envs::RewardMeasure>& enum_names<envs::RewardMeasure>() {
  static const EnumNames<envs::RewardMeasure> n{{envs::RewardMeasure::kLatentKl, "latent_kl"},
                                                {envs::RewardMeasure::kClassKl, "class_kl"}};
  return n;
}
template <>
const EnumNames<envs::TeamReward>& enum_names<envs::TeamReward>() {
  static const EnumNames<envs::TeamReward> n{{envs::TeamReward::kMean, "mean"},
                                             {envs::TeamReward::kSum, "sum"},
                                             {envs::TeamReward::kIndividual, "individual"},
                                             {envs::TeamReward::kDifference, "difference"}};
  return n;
}
}  // namespace m2as

namespace m2as::envs {

StateLayout PerceivedEnvOptions::layout(int latent_dim, int num_modalities) const {
  const int mean_width = state_features() > 0 ? num_modalities * state_features() : latent_dim;
  return StateLayout(candidates(), mean_width, num_modalities, include_sigma(), include_visits(), include_entropy(),
                     include_legs(), decide_in_turn());
}

PerceivedEnv::PerceivedEnv(PerceivedEnvOptions options, torch_modules::M2VAE vae, int num_envs,
                           std::optional<GridMap> map)
    : options_(std::move(options)), vae_(std::move(vae)), worlds_(options_.world(), std::move(map)) {
  options_.world().validate("perceived environment: world");
  if (options_.candidates() < 1)
    throw Error(fmt::format("perceived environment: key 'candidates': expected a positive integer, got {}",
                            options_.candidates()));
  if (num_envs < 1) throw Error(fmt::format("perceived environment: need at least one world, got {}", num_envs));
  if (options_.oracle_samples() < 1) throw Error("perceived environment: key 'oracle_samples' must be positive");
  if (options_.team_reward() == TeamReward::kDifference && options_.reward_measure() != RewardMeasure::kClassKl)
    throw Error(
        "perceived environment: key 'team_reward': difference needs reward_measure class_kl (the gain without a "
        "robot's observation is the class filter's without its likelihood)");
  if (options_.state_features() < 0)
    throw Error(fmt::format("perceived environment: key 'state_features': expected 0 or a positive size, got {}",
                            options_.state_features()));
  if (options_.state_features() > 0 && options_.include_sigma())
    throw Error(
        "perceived environment: key 'include_sigma': σ belongs to μ, and state_features puts the ICM's φ in its "
        "place");
  vae_->eval();
  for (auto& p : vae_->parameters()) p.set_requires_grad(false);
  latent_dim_ = static_cast<int>(vae_->options().latent_dim());
  const auto& names = vae_->modality_names();
  const auto& robots = options_.world().robots().modalities();
  num_robots_ = static_cast<int>(robots.size());
  for (Modality m : robots) {
    const auto it = std::find(names.begin(), names.end(), modality_name(m));
    if (it == names.end()) {
      std::ostringstream msg;
      msg << "perceived environment: a robot carries '" << modality_name(m) << "' but the M2VAE's modalities are";
      for (const auto& n : names) msg << " '" << n << "'";
      throw Error(msg.str());
    }
    const int head = static_cast<int>(it - names.begin());
    const int64_t vae_dim = vae_->options().modalities()[head].size;
    const int sensor_dim = options_.world().sensors().dim(m);
    if (vae_dim != sensor_dim)
      throw Error(
          fmt::format("perceived environment: the M2VAE's '{}' input has size {} but the world's {} gives {} values",
                      modality_name(m), vae_dim, modality_name(m), sensor_dim));
    heads_.push_back(head);
    reading_width_ = std::max(reading_width_, sensor_dim);
  }
  layout_ = options_.layout(latent_dim_, static_cast<int>(names.size()));
  for (int c = 0; c < options_.world().classes().size(); ++c)
    identifying_.push_back(identifying_modalities(options_.world().classes(), c));
  const int N = options_.world().objects().count();
  max_steps_ = options_.max_steps() > 0 ? options_.max_steps() : N + 1;
  envs_.resize(num_envs);
  mu_ = torch::zeros({num_envs, N, latent_dim_});
  logvar_ = torch::zeros({num_envs, N, latent_dim_});
  if (options_.state_features() > 0)
    phi_ = torch::zeros({num_envs, N, static_cast<int64_t>(names.size()) * options_.state_features()});
  rebuild_batch();
}

void PerceivedEnv::set_state_features(torch_modules::ICM icm) {
  if (options_.state_features() <= 0)
    throw Error("perceived environment: an ICM for the state, but key 'state_features' is 0 (the state holds μ)");
  const auto& o = icm->options();
  if (o.feature_dim() != options_.state_features())
    throw Error(fmt::format("perceived environment: key 'state_features' is {} but the ICM's features have size {}",
                            options_.state_features(), o.feature_dim()));
  if (o.input_dim() != reading_width_)
    throw Error(
        fmt::format("perceived environment: the state's ICM reads inputs of size {}, but a raw reading here has {} "
                    "values (an ICM on the policy state, or another world's?)",
                    o.input_dim(), reading_width_));
  if (o.num_heads() != static_cast<int64_t>(vae_->num_modalities()))
    throw Error(fmt::format("perceived environment: the state's ICM knows {} modalities, the M2VAE {}", o.num_heads(),
                            vae_->num_modalities()));
  icm->eval();
  for (auto& p : icm->parameters()) p.set_requires_grad(false);
  state_icm_ = std::move(icm);
}

// ---- episodes and the policy state ----

void PerceivedEnv::start_episode(int env, uint64_t seed, World world) {
  if (options_.include_entropy() && !belief_.defined())
    throw Error("perceived environment: key 'include_entropy' needs a class belief (set_class_belief)");
  auto& s = envs_.at(env);
  s.world = std::move(world);
  s.seed = seed;
  s.rng = Rng(derive_seed(seed, streams::kObservationNoise));
  s.visits.assign(s.world.num_objects(), 0);
  s.observed.assign(s.world.num_objects(), 0);
  s.active.assign(num_robots_, true);
  s.done = false;
  s.stats = EpisodeStats{};
  s.events.clear();
  if (options_.state_features() > 0 && !state_icm_)
    throw Error(
        "perceived environment: key 'state_features' needs the ICM whose features fill the state "
        "(set_state_features)");
  mu_[env].zero_();
  logvar_[env].zero_();
  if (phi_.defined()) phi_[env].zero_();
  if (log_belief_.defined()) log_belief_[env].copy_(belief_.prior(s.world.num_objects()));
  update_candidates(env);
}

void PerceivedEnv::reset(int env, uint64_t seed) {
  envs_.at(env);  // range check before the work
  start_episode(env, seed, std::move(worlds_.worlds_for({seed})[0]));
  rebuild_batch();
}

void PerceivedEnv::reset_all(const std::vector<uint64_t>& seeds) {
  const int E = num_envs();
  if (static_cast<int>(seeds.size()) != E)
    throw Error(fmt::format("perceived environment: reset_all needs {} seeds, got {}", E, seeds.size()));
  auto worlds = worlds_.worlds_for(seeds);
  for (int e = 0; e < E; ++e) start_episode(e, seeds[e], std::move(worlds[e]));
  rebuild_batch();
}

// The I nearest PoIs (by path distance) that robot k's modality has not seen; a robot without
// any is idle; a world whose robots are all idle, or that ran max_steps, is done.
void PerceivedEnv::update_candidates(int env) {
  auto& s = envs_[env];
  s.candidates.assign(num_robots_, {});
  s.distance.assign(num_robots_, {});
  bool any_active = false;
  for (int k = 0; k < num_robots_; ++k) {
    if (!s.active[k]) continue;
    const int64_t bit = int64_t{1} << heads_[k];
    std::vector<std::pair<double, int>> open;
    for (int n = 0; n < s.world.num_objects(); ++n) {
      if (s.visits[n] & bit) continue;
      const auto d = normalised_path_distance(s.world, s.world.robots[k].pose.position, n);
      if (d) open.emplace_back(*d, n);
    }
    std::sort(open.begin(), open.end());
    for (int i = 0; i < std::min<int>(options_.candidates(), static_cast<int>(open.size())); ++i) {
      s.candidates[k].push_back(open[i].second);
      s.distance[k].push_back(open[i].first);
    }
    if (s.candidates[k].empty()) s.active[k] = false;
    any_active = any_active || s.active[k];
  }
  if (!any_active || s.stats.steps >= max_steps_) {
    s.done = true;
    std::fill(s.active.begin(), s.active.end(), false);
  }
}

void PerceivedEnv::rebuild_batch() {
  const int E = num_envs(), K = num_robots_, I = options_.candidates(), S = layout_.dim();
  const int B = E * K;
  batch_.state = torch::zeros({B, S});
  batch_.head = torch::empty({B}, torch::kLong);
  batch_.mask = torch::zeros({B, I + 1}, torch::kBool);
  batch_.active = torch::zeros({B}, torch::kBool);
  batch_.candidate_object = torch::full({B, I}, -1, torch::kLong);
  batch_.candidate_visits = torch::zeros({B, I}, torch::kLong);
  batch_.candidate_distance = torch::zeros({B, I});
  batch_.candidate_needed = torch::zeros({B, I}, torch::kBool);
  float* state = batch_.state.data_ptr<float>();
  auto head = batch_.head.accessor<int64_t, 1>();
  auto mask = batch_.mask.accessor<bool, 2>();
  auto active = batch_.active.accessor<bool, 1>();
  auto object = batch_.candidate_object.accessor<int64_t, 2>();
  auto visits = batch_.candidate_visits.accessor<int64_t, 2>();
  auto distance = batch_.candidate_distance.accessor<float, 2>();
  auto needed = batch_.candidate_needed.accessor<bool, 2>();
  TORCH_INTERNAL_ASSERT(mu_.is_contiguous() && logvar_.is_contiguous());
  const float* mu = mu_.data_ptr<float>();
  const float* logvar = logvar_.data_ptr<float>();
  const int64_t N = mu_.size(1), D = latent_dim_;
  // The mean block's values: μ, or the ICM's φ side by side (state_features).
  const float* mean = phi_.defined() ? phi_.data_ptr<float>() : mu;
  const int64_t mean_width = phi_.defined() ? phi_.size(2) : D;
  TORCH_INTERNAL_ASSERT(!phi_.defined() || phi_.is_contiguous());
  const bool entropy = options_.include_entropy() && log_belief_.defined();
  const double log_c = entropy ? std::log(static_cast<double>(belief_.num_classes())) : 1.0;
  const double* log_b = entropy ? log_belief_.data_ptr<double>() : nullptr;
  const int64_t C = entropy ? log_belief_.size(2) : 0;
  TORCH_INTERNAL_ASSERT(!entropy || log_belief_.is_contiguous());
  std::vector<float> legs(options_.include_legs() ? static_cast<size_t>(I) * I : 0);
  for (int e = 0; e < E; ++e) {
    const auto& s = envs_[e];
    for (int k = 0; k < K; ++k) {
      const int r = e * K + k;
      head[r] = heads_[k];
      if (s.done || s.active.empty() || !s.active[k]) continue;
      active[r] = true;
      mask[r][I] = true;  // NOP
      const unsigned robot_bit = 1u << static_cast<int>(options_.world().robots().modalities()[k]);
      if (!legs.empty()) {
        std::fill(legs.begin(), legs.end(), 0.f);
        robot_legs(e, k, legs.data());
      }
      for (size_t i = 0; i < s.candidates[k].size(); ++i) {
        const int n = s.candidates[k][i];
        mask[r][i] = true;
        object[r][i] = n;
        visits[r][i] = s.observed[n];
        distance[r][i] = static_cast<float>(s.distance[k][i]);
        needed[r][i] = (identifying_[s.world.objects[n].class_id] & robot_bit) != 0;
        const int64_t at = (e * N + n) * D;
        double h = 0;  // H(b_n) / log C
        for (int64_t c = 0; entropy && c < C; ++c) {
          const double lb = log_b[(e * N + n) * C + c];
          if (std::isfinite(lb)) h -= std::exp(lb) * lb;
        }
        layout_.write_slot(state + static_cast<int64_t>(r) * S, static_cast<int>(i),
                           SlotValues{mean + (e * N + n) * mean_width, logvar + at, s.distance[k][i], s.observed[n],
                                      h / log_c, legs.empty() ? nullptr : legs.data() + i * static_cast<size_t>(I)});
      }
    }
  }
}

torch::Tensor PerceivedEnv::permute_candidates(const torch::Tensor& state, const torch::Tensor& perm) const {
  const int64_t I = options_.candidates(), S = layout_.dim();
  if (state.dim() != 2 || state.size(1) != S || perm.dim() != 2 || perm.size(0) != state.size(0) || perm.size(1) != I)
    throw Error(
        fmt::format("perceived environment: permute_candidates needs states [B, {}] and permutations [B, {}]", S, I));
  return state.gather(1, layout_.permutation_columns(perm));
}

torch::Tensor PerceivedEnv::claimed_states(const torch::Tensor& rows, const torch::Tensor& joint) const {
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  if (rows.dim() != 1 || joint.dim() != 1 || joint.size(0) != E * K)
    throw Error(
        fmt::format("perceived environment: claimed_states needs rows int64 [R] and a joint action int64 [{}]", E * K));
  const auto r = rows.to(torch::kLong).contiguous();
  auto out = batch_.state.index_select(0, r);
  const auto* claims = layout_.block(StateLayout::Field::kClaims);
  if (!claims) return out;
  const auto a = joint.to(torch::kLong).contiguous();
  const int64_t* act = a.data_ptr<int64_t>();
  const int64_t* row = r.data_ptr<int64_t>();
  auto object = batch_.candidate_object.accessor<int64_t, 2>();
  auto o = out.accessor<float, 2>();
  for (int64_t j = 0; j < r.numel(); ++j) {
    const int64_t e = row[j] / K, k = row[j] % K;
    for (int64_t t = 0; t < k; ++t) {  // the teammates before robot k
      const int64_t choice = act[e * K + t];
      if (choice < 0 || choice >= I) continue;
      const int64_t n = object[e * K + t][choice];
      if (n < 0) continue;
      for (int i = 0; i < I; ++i)
        if (object[row[j]][i] == n) o[j][claims->start + i * claims->width + heads_[t]] = 1.f;
    }
  }
  return out;
}

void PerceivedEnv::set_class_belief(ClassBelief belief) {
  if (!belief.defined()) throw Error("perceived environment: the class belief is empty");
  if (belief.num_modalities() != vae_->num_modalities())
    throw Error(fmt::format("perceived environment: the class belief covers {} modalities, the M2VAE has {}",
                            belief.num_modalities(), vae_->num_modalities()));
  const auto D = belief.reading_dim();
  if (D != latent_dim_)
    throw Error(
        fmt::format("perceived environment: the class belief is for embeddings of size {}, the M2VAE's latent "
                    "size is {}",
                    D, latent_dim_));
  belief_ = std::move(belief);
  const int64_t E = num_envs(), N = num_objects();
  log_belief_ = belief_.prior(E * N).view({E, N, belief_.num_classes()}).contiguous();
}

// ---- fusion and its information gain (step and expected_gains) ----

PerceivedEnv::Fusion PerceivedEnv::fuse_rows(const FusionRows& rows, int head, const Readings& readings) {
  const auto R = static_cast<int64_t>(rows.env.size());
  Fusion f;
  f.env = torch::tensor(rows.env);
  f.object = torch::tensor(rows.object);
  f.before = {mu_.index({f.env, f.object}), logvar_.index({f.env, f.object})};
  std::vector<int64_t> seen(R);
  for (int64_t j = 0; j < R; ++j) seen[j] = envs_[rows.env[j]].observed[rows.object[j]];
  f.readings = readings(f.before);
  f.after = vae_->fuse(f.before.mu, torch::tensor(seen), head, f.readings);
  f.gain = (options_.kl_direction() == KlDirection::kForward ? torch_modules::kl_divergence(f.before, f.after)
                                                             : torch_modules::kl_divergence(f.after, f.before))
               .contiguous();
  return f;
}

PerceivedEnv::Fusion PerceivedEnv::fuse_rows(const FusionRows& rows, int head, const std::vector<float>& readings) {
  return fuse_rows(rows, head, [&](const torch_modules::Gaussian&) {
    const auto R = static_cast<int64_t>(rows.env.size());
    // A copy: from_blob only views the vector.
    return torch::from_blob(const_cast<float*>(readings.data()), {R, static_cast<int64_t>(readings.size()) / R})
        .clone();
  });
}

std::pair<torch::Tensor, torch::Tensor> PerceivedEnv::class_update(const torch::Tensor& env,
                                                                   const torch::Tensor& object, int head,
                                                                   const torch::Tensor& x, int64_t repeat) {
  if (!belief_.defined())
    throw Error("perceived environment: reward_measure class_kl needs a class belief (set_class_belief)");
  std::vector<torch::Tensor> inputs(vae_->num_modalities());
  inputs[head] = x;
  // y: the mean of the single-modality encoder q(z | {m}), what the class likelihoods were fitted on.
  const auto y = vae_->encode(torch_modules::SubsetMask{1u << head}, inputs).mu;
  auto before = log_belief_.index({env, object});
  if (repeat > 1) before = before.repeat_interleave(repeat, 0);
  auto after = belief_.update(before, head, y);
  return {after, ClassBelief::information(after, before)};
}

float PerceivedEnv::reward_of(double gain, double distance) const {
  return static_cast<float>(options_.reward_scale() * gain - options_.travel_cost() * distance);
}

// ---- a joint step ----

StepResult PerceivedEnv::step(const torch::Tensor& actions) {
  torch::NoGradGuard no_grad;
  const int E = num_envs(), K = num_robots_;
  if (actions.dim() != 1 || actions.size(0) != E * K)
    throw Error(fmt::format("perceived environment: step needs one action per robot and world, int64 [{}]", E * K));
  if (options_.reward_measure() == RewardMeasure::kClassKl && !belief_.defined())
    throw Error("perceived environment: reward_measure class_kl needs a class belief (set_class_belief)");
  const auto act = actions.to(torch::kLong).contiguous();
  std::vector<bool> was_done;
  StepResult out = begin_step(was_done);
  // expected_reward: every candidate's belief gain, float [E·K, I], contiguous, and every action's reward from it.
  torch::Tensor expected;
  if (options_.expected_reward()) {
    expected = torch::full({E * K, options_.candidates()}, -1.0f);
    out.candidate_reward = torch::zeros({E * K, num_actions()});
    out.candidate_valid = torch::zeros({E * K, num_actions()}, torch::kBool);
  }
  const float* expected_gain = expected.defined() ? expected.data_ptr<float>() : nullptr;
  const bool difference = options_.team_reward() == TeamReward::kDifference;
  torch::Tensor start;  // difference, realised: the class beliefs before the step
  if (difference) {
    if (!options_.expected_reward()) start = log_belief_.clone();
    step_object_.assign(E * K, -1);
    step_distance_.assign(E * K, 0.0);
    step_delta_ = torch::zeros({E * K, log_belief_.size(2)}, torch::kDouble);
    step_active_.assign(E * K, 0);
    for (int e = 0; e < E; ++e)
      for (int k = 0; k < K; ++k) step_active_[e * K + k] = !envs_[e].done && envs_[e].active[k];
  }
  // Robots act in index order; within one robot index all worlds are fused in one batch. Robot k's expected gains are
  // those of the beliefs the robots before it left (docs/design.md#reward): what its own observation adds.
  for (int k = 0; k < K; ++k) {
    if (expected_gain) {
      robot_gains(k, GainEstimate::kBelief, streams::kRewardDraws, 0, expected);
      candidate_rewards(k, expected_gain, out);
    }
    robots_act(k, act.data_ptr<int64_t>(), expected_gain, out);
  }
  if (difference) difference_rewards(start, act.data_ptr<int64_t>(), out);
  end_step(was_done, out);
  rebuild_batch();
  return out;
}

// The step's outputs, zero, and its events cleared; `was_done`: the worlds whose episode was over before it.
StepResult PerceivedEnv::begin_step(std::vector<bool>& was_done) {
  const int E = num_envs(), K = num_robots_;
  StepResult out;
  out.team_reward = torch::zeros({E});
  out.robot_reward = torch::zeros({E * K});
  out.kl = torch::zeros({E * K});
  out.class_information = torch::zeros({E * K});
  out.distance = torch::zeros({E * K});
  out.travel_cost = torch::zeros({E * K});
  out.readings = torch::zeros({E * K, reading_width_});
  out.robot_done = torch::zeros({E * K}, torch::kBool);
  out.done = torch::zeros({E}, torch::kBool);
  was_done.resize(E);
  for (int e = 0; e < E; ++e) {
    was_done[e] = envs_[e].done;
    envs_[e].events.assign(K, RobotEvent{});
    for (int k = 0; k < K; ++k) envs_[e].events[k].robot = k;
  }
  return out;
}

// expected_reward: the reward of every action of robot k in every world (scale · expected gain − λ_d · D; NOP 0).
void PerceivedEnv::candidate_rewards(int k, const float* expected_gain, StepResult& out) const {
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  auto cr = out.candidate_reward.accessor<float, 2>();
  auto cv = out.candidate_valid.accessor<bool, 2>();
  for (int e = 0; e < E; ++e) {
    const auto& s = envs_[e];
    if (s.done || !s.active[k]) continue;
    const int row = e * K + k;
    for (size_t i = 0; i < s.candidates[k].size(); ++i) {
      cr[row][i] = reward_of(expected_gain[row * I + i], s.distance[k][i]);
      cv[row][i] = true;
    }
    cv[row][I] = true;  // NOP earns 0
  }
}

// Robot k of every world acts: a NOP makes it idle and closes every PoI for its modality; a candidate is driven to
// and observed, and the observations of all worlds are fused in one batch, which gives their gains and rewards.
void PerceivedEnv::robots_act(int k, const int64_t* actions, const float* expected_gain, StepResult& out) {
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  const int64_t bit = int64_t{1} << heads_[k];
  FusionRows rows;
  std::vector<double> rows_dist, rows_gain;  // rows_gain: the expected reward's gain
  std::vector<float> readings;
  auto dist_out = out.distance.accessor<float, 1>();
  for (int e = 0; e < E; ++e) {
    auto& s = envs_[e];
    if (s.done || !s.active[k]) continue;
    const int64_t choice = actions[e * K + k];
    const int available = static_cast<int>(s.candidates[k].size());
    if (choice == I) {  // NOP: done; PoIs still open for this modality count as visited
      s.active[k] = false;
      for (auto& v : s.visits) v |= bit;
      continue;
    }
    if (choice < 0 || choice >= available)
      throw Error(
          fmt::format("perceived environment: world {}, robot {}: action {} is masked ({} candidates, NOP = {})", e, k,
                      choice, available, I));
    const int n = s.candidates[k][choice];
    dist_out[e * K + k] = static_cast<float>(drive_and_observe(e, k, n, readings));
    rows.env.push_back(e);
    rows.object.push_back(n);
    rows_dist.push_back(s.distance[k][choice]);
    if (expected_gain) rows_gain.push_back(expected_gain[(e * K + k) * I + choice]);
  }
  if (rows.env.empty()) return;
  const auto fused = fuse_rows(rows, heads_[k], readings);
  mu_.index_put_({fused.env, fused.object}, fused.after.mu);
  logvar_.index_put_({fused.env, fused.object}, fused.after.logvar);
  // The class filter takes the same readings; its information is the class_kl reward's gain.
  torch::Tensor class_info;
  if (belief_.defined()) {
    auto [after, info] = class_update(fused.env, fused.object, heads_[k], fused.readings);
    if (step_delta_.defined() && options_.team_reward() == TeamReward::kDifference) {
      const auto rows_k = fused.env * K + k;
      step_delta_.index_put_({rows_k}, after - log_belief_.index({fused.env, fused.object}));
      for (size_t j = 0; j < rows.env.size(); ++j) {
        step_object_[rows.env[j] * K + k] = rows.object[j];
        step_distance_[rows.env[j] * K + k] = rows_dist[j];
      }
    }
    log_belief_.index_put_({fused.env, fused.object}, after);
    class_info = info.to(torch::kFloat).contiguous();
  }
  auto reward = out.robot_reward.accessor<float, 1>();
  auto travel_out = out.travel_cost.accessor<float, 1>();
  auto kl_out = out.kl.accessor<float, 1>();
  auto class_out = out.class_information.accessor<float, 1>();
  const auto x = fused.readings.size(1);
  out.readings.index_put_({fused.env * K + k, torch::indexing::Slice(0, x)}, fused.readings);
  if (phi_.defined()) {  // the frozen ICM's φ of this reading, in its modality's place of the PoI's features
    torch::NoGradGuard no_grad;
    const auto padded = torch::constant_pad_nd(fused.readings, {0, reading_width_ - x});
    const auto phi = state_icm_->features(padded, torch::full({padded.size(0)}, heads_[k], torch::kLong));
    const int64_t F = options_.state_features();
    phi_.index_put_({fused.env, fused.object, torch::indexing::Slice(heads_[k] * F, (heads_[k] + 1) * F)}, phi);
  }
  const float* gain = options_.reward_measure() == RewardMeasure::kClassKl
                          ? (class_info.defined() ? class_info.data_ptr<float>() : nullptr)
                          : fused.gain.data_ptr<float>();
  TORCH_INTERNAL_ASSERT(gain, "step() checks for the class belief first");
  for (size_t j = 0; j < rows.env.size(); ++j) {
    const int e = static_cast<int>(rows.env[j]);
    envs_[e].visits[rows.object[j]] |= bit;
    envs_[e].observed[rows.object[j]] |= bit;
    envs_[e].events[k].kl = gain[j];
    kl_out[e * K + k] = gain[j];
    if (class_info.defined()) class_out[e * K + k] = class_info.data_ptr<float>()[j];
    reward[e * K + k] = reward_of(expected_gain ? rows_gain[j] : static_cast<double>(gain[j]), rows_dist[j]);
    travel_out[e * K + k] = static_cast<float>(options_.travel_cost() * rows_dist[j]);
  }
}

// D_k = G − G_{−k}: only the PoI robot k observed differs between the two, so G − G_{−k} = KL(b ‖ b_0) − KL(b_{−k} ‖
// b_0) there, with b the belief now, b_0 the one at the step's start and b_{−k} ∝ b / (robot k's likelihood). Its
// expectation over k's reading is the filter's information on b_{−k} (docs/design.md#difference-reward), so
// expected_reward evaluates every candidate of robot k on the beliefs without its own observation.
void PerceivedEnv::difference_rewards(const torch::Tensor& start, const int64_t* actions, StepResult& out) {
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  out.difference_reward = torch::zeros({E * K});
  auto d = out.difference_reward.accessor<float, 1>();
  torch::Tensor gains;
  if (options_.expected_reward()) gains = torch::full({E * K, I}, -1.0f);
  for (int k = 0; k < K; ++k) {
    std::vector<int64_t> rows, env, object;
    for (int e = 0; e < E; ++e)
      if (step_object_[e * K + k] >= 0) {
        rows.push_back(e * K + k);
        env.push_back(e);
        object.push_back(step_object_[e * K + k]);
      }
    const auto r = torch::tensor(rows), en = torch::tensor(env), ob = torch::tensor(object);
    torch::Tensor now, without;
    if (!rows.empty()) {
      now = log_belief_.index({en, ob});
      without = now - step_delta_.index_select(0, r);
      without = without - without.logsumexp(1, /*keepdim=*/true);
    }
    if (gains.defined()) {
      // Every candidate of robot k as if it had not observed: the beliefs without its own likelihood, and the robots
      // that chose NOP in this step as still deciding.
      std::vector<bool> stopped(E, false);
      for (int e = 0; e < E; ++e) {
        const auto& s = envs_[e];
        if (step_active_[e * K + k] && !s.active[k]) {
          envs_[e].active[k] = true;
          stopped[e] = true;
        }
      }
      if (!rows.empty()) log_belief_.index_put_({en, ob}, without);
      robot_gains(k, GainEstimate::kBelief, streams::kRewardDraws, 0, gains);
      if (!rows.empty()) log_belief_.index_put_({en, ob}, now);
      candidate_rewards(k, gains.data_ptr<float>(), out);
      for (int e = 0; e < E; ++e)
        if (stopped[e]) envs_[e].active[k] = false;
      auto g = gains.accessor<float, 2>();
      for (size_t j = 0; j < rows.size(); ++j) {
        const int64_t choice = actions[rows[j]];
        d[rows[j]] = reward_of(g[rows[j]][choice], step_distance_[rows[j]]);
      }
    } else if (!rows.empty()) {
      const auto b0 = start.index({en, ob});
      const auto gain = (ClassBelief::information(now, b0) - ClassBelief::information(without, b0)).contiguous();
      const double* p = gain.data_ptr<double>();
      for (size_t j = 0; j < rows.size(); ++j) d[rows[j]] = reward_of(p[j], step_distance_[rows[j]]);
    }
  }
}

// Robot k of world `env` drives to PoI n and observes it (observe_by_robot's draws from the episode's stream, with
// the path to the object descended once), appending the reading; returns the metres driven.
double PerceivedEnv::drive_and_observe(int env, int k, int n, std::vector<float>& readings) {
  auto& s = envs_[env];
  auto& robot = s.world.robots[k];
  const auto metres = path_distance(s.world, robot.pose.position, n);
  const auto stop = approach_pose(s.world, robot.pose.position, n);
  if (!metres || !stop) throw Error(fmt::format("perceived environment: object {} became unreachable", n));
  if (record_paths_) s.events[k].path = path_to_object(s.world, robot.pose.position, n);
  const auto obs =
      observe_from(s.world, robot.modality,
                   perturb_pose(observation_pose(s.world, n, stop->position), s.world.observation, s.rng), s.rng);
  robot.pose = *stop;
  readings.insert(readings.end(), obs.reading.begin(), obs.reading.end());
  s.events[k].object = n;
  s.events[k].distance = *metres;
  s.stats.path_length += *metres;
  s.stats.observations += 1;
  return *metres;
}

// The team rewards and episode totals, the next candidates and who is done.
void PerceivedEnv::end_step(const std::vector<bool>& was_done, StepResult& out) {
  const int E = num_envs(), K = num_robots_;
  auto reward = out.robot_reward.accessor<float, 1>();
  auto team = out.team_reward.accessor<float, 1>();
  auto robot_done = out.robot_done.accessor<bool, 1>();
  auto done = out.done.accessor<bool, 1>();
  for (int e = 0; e < E; ++e) {
    auto& s = envs_[e];
    if (was_done[e]) {
      done[e] = true;
      for (int k = 0; k < K; ++k) robot_done[e * K + k] = true;
      continue;
    }
    double sum = 0;
    for (int k = 0; k < K; ++k) sum += reward[e * K + k];
    team[e] = static_cast<float>(options_.team_reward() == TeamReward::kSum ? sum : sum / K);
    s.stats.steps += 1;
    s.stats.team_return += team[e];
    update_candidates(e);
    done[e] = s.done;
    for (int k = 0; k < K; ++k) robot_done[e * K + k] = s.done || !s.active[k];
  }
}

}  // namespace m2as::envs
