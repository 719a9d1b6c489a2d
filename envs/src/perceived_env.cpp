// The perceived environment of docs/design.md#perceived-environment: state construction, joint steps with in-place
// fusion and the KL reward, and the privileged expected information gain of every candidate.
#include "m2as/envs/perceived_env.h"

#include <algorithm>
#include <exception>
#include <limits>
#include <numeric>
#include <sstream>
#include <thread>
#include <tuple>
#include <unordered_map>

#include <fmt/format.h>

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
                                             {envs::TeamReward::kIndividual, "individual"}};
  return n;
}
}  // namespace m2as

namespace m2as::envs {
namespace {

// The random streams of an episode beside the world's own (map 0, objects 1, robots 2 of the
// episode seed, world.cpp), each named by a path of indices under the episode's seed
// (docs/design.md#reproducibility), so that no two collide whatever the number of objects,
// robots or steps.
enum Stream : uint64_t { kObservationNoise = 7, kPrivilegedGains = 1000, kBeliefGains = 5000, kLatticeShift = 9000 };
// expected_reward's set of belief-gain draws: not the evaluator's (0, and its check 3) nor the greedy policy's (1).
constexpr uint64_t kRewardDraws = 2;

// The simulated draws of `kind` at joint step `step` for robot `robot` and object `object`;
// `draws` != 0 names an independent set of them (the policy's own, docs/design.md#expected-gains).
uint64_t gain_stream(uint64_t seed, Stream kind, int step, int robot, int object, uint64_t draws) {
  uint64_t s = derive_seed(
      derive_seed(derive_seed(derive_seed(seed, kind), static_cast<uint64_t>(step)), static_cast<uint64_t>(robot)),
      static_cast<uint64_t>(object));
  return draws == 0 ? s : derive_seed(s, draws);
}

}  // namespace

std::vector<int64_t> PerceivedEnvOptions::candidate_blocks(int latent_dim, int num_modalities) const {
  std::vector<int64_t> b{latent_dim, 1};
  if (include_sigma()) b.push_back(latent_dim);
  if (include_visits()) b.push_back(num_modalities);
  return b;
}

int PerceivedEnvOptions::state_dim(int latent_dim, int num_modalities) const {
  const int I = candidates();
  return I * latent_dim + I + (include_sigma() ? I * latent_dim : 0) + (include_visits() ? I * num_modalities : 0);
}

PerceivedEnv::PerceivedEnv(PerceivedEnvOptions options, torch_modules::M2VAE vae, int num_envs,
                           std::optional<GridMap> map)
    : options_(std::move(options)), vae_(std::move(vae)), map_(std::move(map)) {
  options_.world().validate("perceived environment: world");
  if (options_.candidates() < 1)
    throw Error(fmt::format("perceived environment: key 'candidates': expected a positive integer, got {}",
                            options_.candidates()));
  if (num_envs < 1) throw Error(fmt::format("perceived environment: need at least one world, got {}", num_envs));
  if (options_.oracle_samples() < 1) throw Error("perceived environment: key 'oracle_samples' must be positive");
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
  }
  state_dim_ = options_.state_dim(latent_dim_, static_cast<int>(names.size()));
  for (int c = 0; c < options_.world().classes().size(); ++c)
    identifying_.push_back(identifying_modalities(options_.world().classes(), c));
  {  // State column c of the layout (μ_1..μ_I, D_1..D_I [, σ_1..σ_I] [, v_1..v_I]) = base + stride · slot + off.
    const int64_t I = options_.candidates(), D = latent_dim_, M = static_cast<int64_t>(names.size());
    std::vector<int64_t> slot, base, stride, off;
    auto block = [&](int64_t start, int64_t width) {
      for (int64_t i = 0; i < I; ++i)
        for (int64_t o = 0; o < width; ++o)
          slot.push_back(i), base.push_back(start), stride.push_back(width), off.push_back(o);
    };
    block(0, D);
    block(I * D, 1);
    int64_t next = I * D + I;
    if (options_.include_sigma()) block(next, D), next += I * D;
    if (options_.include_visits()) block(next, M);
    layout_slot_ = torch::tensor(slot), layout_base_ = torch::tensor(base);
    layout_stride_ = torch::tensor(stride), layout_off_ = torch::tensor(off);
  }
  const int N = options_.world().objects().count();
  max_steps_ = options_.max_steps() > 0 ? options_.max_steps() : N + 1;
  envs_.resize(num_envs);
  mu_ = torch::zeros({num_envs, N, latent_dim_});
  logvar_ = torch::zeros({num_envs, N, latent_dim_});
  rebuild_batch();
}

World PerceivedEnv::build_world(uint64_t seed) const {
  return map_ ? make_world(*map_, options_.world(), seed) : make_world(options_.world(), seed);
}

void PerceivedEnv::start_episode(int env, uint64_t seed, World world) {
  auto& s = envs_.at(env);
  s.world = std::move(world);
  s.seed = seed;
  s.rng = Rng(derive_seed(seed, kObservationNoise));
  s.visits.assign(s.world.num_objects(), 0);
  s.observed.assign(s.world.num_objects(), 0);
  s.active.assign(num_robots_, true);
  s.done = false;
  s.stats = EpisodeStats{};
  s.events.clear();
  mu_[env].zero_();
  logvar_[env].zero_();
  update_candidates(env);
}

void PerceivedEnv::reset(int env, uint64_t seed) {
  envs_.at(env);  // range check before the work
  start_episode(env, seed, std::move(worlds_for({seed})[0]));
  rebuild_batch();
}

void PerceivedEnv::keep_worlds(size_t capacity) {
  keep_capacity_ = capacity;
  if (capacity == 0) kept_.clear();
}

std::vector<World> PerceivedEnv::worlds_for(const std::vector<uint64_t>& seeds) {
  const int E = static_cast<int>(seeds.size());
  std::vector<World> worlds(E);
  std::vector<int> first(E, -1);  // per world: the earlier world of the same seed, if any
  std::vector<int> build_list;    // worlds to build: first of their seed and not kept
  for (int e = 0; e < E; ++e) {
    for (int f = 0; f < e && first[e] < 0; ++f)
      if (seeds[f] == seeds[e]) first[e] = f;
    if (first[e] >= 0) continue;
    const auto kept = kept_.find(seeds[e]);
    if (kept != kept_.end())
      worlds[e] = kept->second;
    else
      build_list.push_back(e);
  }
  // A world depends on its seed only, so building them on several threads changes nothing.
  // (std::thread, not at::parallel_for: that one is serial in code compiled without -fopenmp.)
  const int B = static_cast<int>(build_list.size());
  std::vector<std::exception_ptr> failed(B);
  const int T = std::max(1, std::min(B, at::get_num_threads()));
  const auto build = [&](int t) {
    for (int b = t; b < B; b += T) try {
        worlds[build_list[b]] = build_world(seeds[build_list[b]]);
      } catch (...) {
        failed[b] = std::current_exception();
      }
  };
  std::vector<std::thread> helpers;
  for (int t = 1; t < T; ++t) helpers.emplace_back(build, t);
  build(0);
  for (auto& h : helpers) h.join();
  for (const auto& f : failed)  // the first world's error, as a serial build would give it
    if (f) std::rethrow_exception(f);
  for (int e : build_list)
    if (kept_.size() < keep_capacity_) kept_.emplace(seeds[e], worlds[e]);
  for (int e = 0; e < E; ++e)
    if (first[e] >= 0) worlds[e] = worlds[first[e]];
  return worlds;
}

void PerceivedEnv::reset_all(const std::vector<uint64_t>& seeds) {
  const int E = num_envs();
  if (static_cast<int>(seeds.size()) != E)
    throw Error(fmt::format("perceived environment: reset_all needs {} seeds, got {}", E, seeds.size()));
  auto worlds = worlds_for(seeds);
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
  const int E = num_envs(), K = num_robots_, I = options_.candidates(), D = latent_dim_;
  const int M = static_cast<int>(vae_->num_modalities());
  const int B = E * K;
  batch_.state = torch::zeros({B, state_dim_});
  batch_.head = torch::empty({B}, torch::kLong);
  batch_.mask = torch::zeros({B, I + 1}, torch::kBool);
  batch_.active = torch::zeros({B}, torch::kBool);
  batch_.candidate_object = torch::full({B, I}, -1, torch::kLong);
  batch_.candidate_visits = torch::zeros({B, I}, torch::kLong);
  batch_.candidate_distance = torch::zeros({B, I});
  batch_.candidate_needed = torch::zeros({B, I}, torch::kBool);
  auto state = batch_.state.accessor<float, 2>();
  auto head = batch_.head.accessor<int64_t, 1>();
  auto mask = batch_.mask.accessor<bool, 2>();
  auto active = batch_.active.accessor<bool, 1>();
  auto object = batch_.candidate_object.accessor<int64_t, 2>();
  auto visits = batch_.candidate_visits.accessor<int64_t, 2>();
  auto distance = batch_.candidate_distance.accessor<float, 2>();
  auto needed = batch_.candidate_needed.accessor<bool, 2>();
  auto mu = mu_.accessor<float, 3>();
  auto logvar = logvar_.accessor<float, 3>();
  for (int e = 0; e < E; ++e) {
    const auto& s = envs_[e];
    for (int k = 0; k < K; ++k) {
      const int r = e * K + k;
      head[r] = heads_[k];
      if (s.done || s.active.empty() || !s.active[k]) continue;
      active[r] = true;
      mask[r][I] = true;  // NOP
      for (size_t i = 0; i < s.candidates[k].size(); ++i) {
        const int n = s.candidates[k][i];
        mask[r][i] = true;
        object[r][i] = n;
        visits[r][i] = s.observed[n];
        distance[r][i] = static_cast<float>(s.distance[k][i]);
        const unsigned robot_bit = 1u << static_cast<int>(options_.world().robots().modalities()[k]);
        needed[r][i] = (identifying_[s.world.objects[n].class_id] & robot_bit) != 0;
        // Layout: μ_1..μ_I, D_1..D_I [, σ_1..σ_I] [, v_1..v_I].
        for (int d = 0; d < D; ++d) state[r][i * D + d] = mu[e][n][d];
        state[r][I * D + i] = static_cast<float>(s.distance[k][i]);
        int offset = I * D + I;
        if (options_.include_sigma()) {
          for (int d = 0; d < D; ++d) state[r][offset + i * D + d] = std::exp(0.5f * logvar[e][n][d]);
          offset += I * D;
        }
        if (options_.include_visits())
          for (int m = 0; m < M; ++m) state[r][offset + i * M + m] = (s.observed[n] >> m) & 1 ? 1.f : 0.f;
      }
    }
  }
}

ClassBelief::ClassBelief(std::vector<torch_modules::GaussianNaiveBayes> by_subset, torch::Tensor log_prior,
                         double smoothing)
    : by_subset_(std::move(by_subset)), log_prior_(log_prior.to(torch::kDouble)), smoothing_(smoothing) {
  if (!(smoothing >= 0.0 && smoothing < 1.0))
    throw Error(fmt::format("class belief: smoothing must be in [0, 1), got {}", smoothing));
  const size_t S = by_subset_.size();
  if (S < 2 || (S & (S - 1)) != 0)
    throw Error(fmt::format("class belief: need one classifier per subset mask 0 .. 2^M - 1, got {}", S));
  if (log_prior_.dim() != 1) throw Error("class belief: the log prior must be [C]");
  for (size_t s = 1; s < S; ++s)
    if (!by_subset_[s].means().defined() || by_subset_[s].means().size(0) != log_prior_.size(0))
      throw Error(
          fmt::format("class belief: the classifier of subset {} is missing or has another class count than the "
                      "prior's {}",
                      s, log_prior_.size(0)));
}

int ClassBelief::num_modalities() const {
  int m = 0;
  while ((size_t{1} << m) < by_subset_.size()) ++m;
  return m;
}

torch::Tensor ClassBelief::log_posterior(const torch::Tensor& mu, const std::vector<int64_t>& visits) const {
  if (!defined()) throw Error("class belief: not set");
  const int64_t R = mu.size(0);
  auto out = log_prior_.unsqueeze(0).expand({R, num_classes()}).clone();
  std::vector<std::vector<int64_t>> rows(by_subset_.size());
  for (int64_t r = 0; r < R; ++r) {
    const auto v = static_cast<size_t>(visits[r]);
    if (v >= by_subset_.size()) throw Error(fmt::format("class belief: visit mask {} out of range", v));
    if (v != 0) rows[v].push_back(r);
  }
  for (size_t s = 1; s < rows.size(); ++s) {
    if (rows[s].empty()) continue;
    auto idx = torch::tensor(rows[s]);
    auto p = torch::softmax(by_subset_[s].joint_log_likelihood(mu.index_select(0, idx)), 1);
    out.index_put_({idx}, ((1.0 - smoothing_) * p + smoothing_ * log_prior_.exp()).log());
  }
  return out;
}

torch::Tensor ClassBelief::information(const torch::Tensor& mu_before, const std::vector<int64_t>& visits_before,
                                       const torch::Tensor& mu_after, const std::vector<int64_t>& visits_after) const {
  auto lb = log_posterior(mu_before, visits_before), la = log_posterior(mu_after, visits_after);
  // Σ_c p_a (log p_a − log p_b); classes impossible after (p_a = 0) add nothing.
  auto term = torch::where(la > -std::numeric_limits<double>::infinity(), la.exp() * (la - lb), torch::zeros_like(la));
  return term.sum(1).clamp_min(0.0).to(torch::kFloat);
}

void PerceivedEnv::set_class_belief(ClassBelief belief) {
  if (!belief.defined()) throw Error("perceived environment: the class belief is empty");
  if (belief.num_modalities() != vae_->num_modalities())
    throw Error(fmt::format("perceived environment: the class belief covers {} modalities, the M2VAE has {}",
                            belief.num_modalities(), vae_->num_modalities()));
  const auto D = belief.by_subset()[1].means().size(1);
  if (D != latent_dim_)
    throw Error(
        fmt::format("perceived environment: the class belief is for embeddings of size {}, the M2VAE's latent "
                    "size is {}",
                    D, latent_dim_));
  belief_ = std::move(belief);
}

torch::Tensor PerceivedEnv::information_gain(const torch_modules::Gaussian& before,
                                             const torch_modules::Gaussian& after, const std::vector<int64_t>& seen,
                                             int head) const {
  if (options_.reward_measure() == RewardMeasure::kClassKl) {
    if (!belief_.defined())
      throw Error("perceived environment: reward_measure class_kl needs a class belief (set_class_belief)");
    std::vector<int64_t> now(seen);
    for (auto& v : now) v |= int64_t{1} << head;
    return belief_.information(before.mu, seen, after.mu, now);
  }
  return options_.kl_direction() == KlDirection::kForward ? torch_modules::kl_divergence(before, after)
                                                          : torch_modules::kl_divergence(after, before);
}

StepResult PerceivedEnv::step(const torch::Tensor& actions) {
  torch::NoGradGuard no_grad;
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  if (actions.dim() != 1 || actions.size(0) != E * K)
    throw Error(fmt::format("perceived environment: step needs one action per robot and world, int64 [{}]", E * K));
  const auto act = actions.to(torch::kLong).contiguous();
  const int64_t* a = act.data_ptr<int64_t>();
  StepResult out;
  out.team_reward = torch::zeros({E});
  out.robot_reward = torch::zeros({E * K});
  out.kl = torch::zeros({E * K});
  out.distance = torch::zeros({E * K});
  out.robot_done = torch::zeros({E * K}, torch::kBool);
  out.done = torch::zeros({E}, torch::kBool);
  auto reward = out.robot_reward.accessor<float, 1>();
  auto kl_out = out.kl.accessor<float, 1>();
  auto dist_out = out.distance.accessor<float, 1>();

  std::vector<bool> was_done(E);
  for (int e = 0; e < E; ++e) {
    was_done[e] = envs_[e].done;
    envs_[e].events.assign(K, RobotEvent{});
    for (int k = 0; k < K; ++k) envs_[e].events[k].robot = k;
  }
  // expected_reward: every candidate's belief gain in the state the robots decided on.
  torch::Tensor expected;  // float [E·K, I], contiguous (expected_gains fills a fresh tensor)
  if (options_.expected_reward()) expected = expected_gains(GainEstimate::kBelief, kRewardDraws);
  const float* expected_gain = expected.defined() ? expected.data_ptr<float>() : nullptr;
  // r = scale · gain − λ_d · D (docs/design.md#reward), of the chosen candidate and, for the
  // reward head, of every candidate.
  const auto reward_of = [&](double gain, double distance) {
    return static_cast<float>(options_.reward_scale() * gain - options_.travel_cost() * distance);
  };
  if (expected_gain) {  // every action's reward, before anything moves
    const int64_t A = I + 1;
    out.candidate_reward = torch::zeros({E * K, A});
    out.candidate_valid = torch::zeros({E * K, A}, torch::kBool);
    auto cr = out.candidate_reward.accessor<float, 2>();
    auto cv = out.candidate_valid.accessor<bool, 2>();
    for (int e = 0; e < E; ++e)
      for (int k = 0; k < K; ++k) {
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
  // Robots act in index order; within one robot index all worlds are fused in one batch.
  for (int k = 0; k < K; ++k) {
    const int64_t bit = int64_t{1} << heads_[k];
    std::vector<int> rows_env, rows_obj;
    std::vector<double> rows_dist, rows_gain;  // rows_gain: the expected reward's gain
    std::vector<float> readings;
    for (int e = 0; e < E; ++e) {
      auto& s = envs_[e];
      if (s.done || !s.active[k]) continue;
      const int64_t choice = a[e * K + k];
      const int available = static_cast<int>(s.candidates[k].size());
      if (choice == I) {  // NOP: done; PoIs still open for this modality count as visited
        s.active[k] = false;
        for (auto& v : s.visits) v |= bit;
        continue;
      }
      if (choice < 0 || choice >= available)
        throw Error(
            fmt::format("perceived environment: world {}, robot {}: action {} is masked ({} candidates, NOP = {})", e,
                        k, choice, available, I));
      const int n = s.candidates[k][choice];
      auto& robot = s.world.robots[k];
      const auto metres = path_distance(s.world, robot.pose.position, n);
      const auto stop = approach_pose(s.world, robot.pose.position, n);
      if (!metres || !stop) throw Error(fmt::format("perceived environment: object {} became unreachable", n));
      if (record_paths_) s.events[k].path = path_to_object(s.world, robot.pose.position, n);
      // observe_by_robot's draws, with the path to the object descended once.
      const auto obs =
          observe_from(s.world, robot.modality,
                       perturb_pose(observation_pose(s.world, n, stop->position), s.world.observation, s.rng), s.rng);
      robot.pose = *stop;
      readings.insert(readings.end(), obs.reading.begin(), obs.reading.end());
      rows_env.push_back(e);
      rows_obj.push_back(n);
      rows_dist.push_back(s.distance[k][choice]);
      if (expected_gain) rows_gain.push_back(expected_gain[(e * K + k) * I + choice]);
      s.events[k].object = n;
      s.events[k].distance = *metres;
      dist_out[e * K + k] = static_cast<float>(*metres);
      s.stats.path_length += *metres;
      s.stats.observations += 1;
    }
    if (rows_env.empty()) continue;
    const int64_t R = static_cast<int64_t>(rows_env.size());
    auto env_idx = torch::tensor(std::vector<int64_t>(rows_env.begin(), rows_env.end()));
    auto obj_idx = torch::tensor(std::vector<int64_t>(rows_obj.begin(), rows_obj.end()));
    torch_modules::Gaussian before{mu_.index({env_idx, obj_idx}), logvar_.index({env_idx, obj_idx})};
    std::vector<int64_t> seen(R);
    for (int64_t j = 0; j < R; ++j) seen[j] = envs_[rows_env[j]].observed[rows_obj[j]];
    auto x = torch::from_blob(readings.data(), {R, static_cast<int64_t>(readings.size()) / R}).clone();
    auto after = vae_->fuse(before.mu, torch::tensor(seen), heads_[k], x);
    auto kl = information_gain(before, after, seen, heads_[k]).contiguous();
    mu_.index_put_({env_idx, obj_idx}, after.mu);
    logvar_.index_put_({env_idx, obj_idx}, after.logvar);
    const float* klp = kl.data_ptr<float>();
    for (int64_t j = 0; j < R; ++j) {
      const int e = rows_env[j];
      envs_[e].visits[rows_obj[j]] |= bit;
      envs_[e].observed[rows_obj[j]] |= bit;
      envs_[e].events[k].kl = klp[j];
      kl_out[e * K + k] = klp[j];
      const double gain = expected_gain ? rows_gain[j] : static_cast<double>(klp[j]);
      reward[e * K + k] = reward_of(gain, rows_dist[j]);
    }
  }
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
  rebuild_batch();
  return out;
}

torch::Tensor PerceivedEnv::permute_candidates(const torch::Tensor& state, const torch::Tensor& perm) const {
  const int64_t I = options_.candidates();
  if (state.dim() != 2 || state.size(1) != state_dim_ || perm.dim() != 2 || perm.size(0) != state.size(0) ||
      perm.size(1) != I)
    throw Error(fmt::format("perceived environment: permute_candidates needs states [B, {}] and permutations [B, {}]",
                            state_dim_, I));
  const int64_t B = state.size(0);
  auto expand = [&](const torch::Tensor& row) { return row.unsqueeze(0).expand({B, state_dim_}); };
  auto columns = expand(layout_base_) + expand(layout_stride_) * perm.to(torch::kLong).gather(1, expand(layout_slot_)) +
                 expand(layout_off_);
  return state.gather(1, columns);
}

torch::Tensor lattice_normal(int n, const torch::Tensor& shift) {
  // The Fibonacci lattice: n = F_k points (i / n, i · F_{k−1} / n) mod 1, the rank-1 lattice of
  // the lowest discrepancy in two dimensions (Niederreiter 1992, §5), shifted by `shift` mod 1
  // (Cranley & Patterson 1976) and mapped through the normal quantile z = √2 erfinv(2u − 1).
  int64_t previous = 1, current = 2;
  while (current < n) std::tie(previous, current) = std::make_pair(current, previous + current);
  if (n < 3 || current != n)
    throw Error(
        fmt::format("lattice rule: {} points is not a Fibonacci number >= 3 (e.g. 144, 233, 377, 610, 987)", n));
  if (shift.numel() != 2) throw Error("lattice rule: the shift must have two values");
  auto i = torch::arange(n, torch::kDouble);
  auto u = torch::stack({i / n, (i * static_cast<double>(previous)).remainder(n) / n}, 1);
  u = (u + shift.to(torch::kDouble).view({1, 2})).remainder(1.0);
  return (2.0 * u - 1.0).erfinv() * std::sqrt(2.0);
}

torch::Tensor PerceivedEnv::expected_gains(GainEstimate estimate, uint64_t draws, int lattice) {
  torch::NoGradGuard no_grad;
  const bool rule = lattice > 0 && estimate == GainEstimate::kBelief;
  torch::Tensor rule_nodes;  // float [S, 2]
  if (rule) {
    if (latent_dim_ != 2)
      throw Error(
          fmt::format("perceived environment: the lattice rule of the belief gains is for 2-D latent spaces, "
                      "this M2VAE's has {} dimensions (use random draws: evaluate.gain_lattice: 0)",
                      latent_dim_));
    auto gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(kLatticeShift, draws));
    rule_nodes = lattice_normal(lattice, at::rand({2}, gen, torch::kDouble)).to(torch::kFloat);
  }
  const int E = num_envs(), K = num_robots_, I = options_.candidates();
  const int S = rule ? lattice : options_.oracle_samples();
  const int64_t D = latent_dim_;
  auto gains = torch::full({E * K, I}, -1.0f);
  auto g = gains.accessor<float, 2>();
  TORCH_INTERNAL_ASSERT(mu_.is_contiguous() && logvar_.is_contiguous());
  const float* mup = mu_.data_ptr<float>();
  const float* lvp = logvar_.data_ptr<float>();
  const int64_t N = mu_.size(1);
  for (int k = 0; k < K; ++k) {
    std::vector<int64_t> rows_env, rows_obj;
    std::vector<float> readings;
    // The (world, slot)s of each group of S rows. With the lattice rule a gain depends only on
    // the belief (μ, log σ², visits) and the modality, so equal beliefs (e.g. every PoI nobody
    // has seen) share one group.
    std::vector<std::vector<std::pair<int, int>>> members;
    std::unordered_map<std::string, size_t> group_of;
    for (int e = 0; e < E; ++e) {
      const auto& s = envs_[e];
      if (s.done || !s.active[k]) continue;
      for (size_t i = 0; i < s.candidates[k].size(); ++i) {
        const int n = s.candidates[k][i];
        if (rule) {
          std::string key(reinterpret_cast<const char*>(mup + (e * N + n) * D), D * sizeof(float));
          key.append(reinterpret_cast<const char*>(lvp + (e * N + n) * D), D * sizeof(float));
          key.append(reinterpret_cast<const char*>(&s.observed[n]), sizeof(s.observed[n]));
          const auto [it, fresh] = group_of.emplace(std::move(key), members.size());
          if (!fresh) {
            members[it->second].emplace_back(e, static_cast<int>(i));
            continue;
          }
        }
        members.push_back({{e, static_cast<int>(i)}});
        if (estimate == GainEstimate::kPrivileged) {
          // Its own stream per (episode, step, robot, object): the world's stream is untouched.
          Rng sim(gain_stream(s.seed, kPrivilegedGains, s.stats.steps, k, n, draws));
          // observe_by_robot's draws, with the path to the object descended once for all S.
          const auto stop = approach_pose(s.world, s.world.robots[k].pose.position, n);
          if (!stop) throw Error(fmt::format("perceived environment: object {} became unreachable", n));
          const Pose2 view = observation_pose(s.world, n, stop->position);
          const Modality modality = s.world.robots[k].modality;
          for (int j = 0; j < S; ++j) {
            const auto obs = observe_from(s.world, modality, perturb_pose(view, s.world.observation, sim), sim);
            readings.insert(readings.end(), obs.reading.begin(), obs.reading.end());
          }
        }
        for (int j = 0; j < S; ++j) {
          rows_env.push_back(e);
          rows_obj.push_back(n);
        }
      }
    }
    if (rows_env.empty()) continue;
    const int64_t R = static_cast<int64_t>(rows_env.size());
    auto env_idx = torch::tensor(rows_env), obj_idx = torch::tensor(rows_obj);
    torch_modules::Gaussian before{mu_.index({env_idx, obj_idx}), logvar_.index({env_idx, obj_idx})};
    std::vector<int64_t> seen(R);
    for (int64_t j = 0; j < R; ++j) seen[j] = envs_[rows_env[j]].observed[rows_obj[j]];
    torch::Tensor x;
    if (estimate == GainEstimate::kPrivileged) {
      x = torch::from_blob(readings.data(), {R, static_cast<int64_t>(readings.size()) / R}).clone();
    } else {
      // Common random numbers: in a world, draw j is the same ε_j for every candidate of robot k.
      std::vector<torch::Tensor> eps;
      int last_env = -1;
      torch::Tensor env_eps;
      for (int64_t j = 0; j < R; j += S) {
        const int e = static_cast<int>(rows_env[j]);
        if (rule) {
          env_eps = rule_nodes;
        } else if (e != last_env) {
          const uint64_t stream = gain_stream(envs_[e].seed, kBeliefGains, envs_[e].stats.steps, k, 0, draws);
          auto gen = at::make_generator<at::CPUGeneratorImpl>(stream);
          env_eps = at::randn({S, latent_dim_}, gen);
          last_env = e;
        }
        eps.push_back(env_eps);
      }
      x = vae_->decode(heads_[k], before.mu + (0.5 * before.logvar).exp() * torch::cat(eps));
    }
    auto kl = information_gain(before, vae_->fuse(before.mu, torch::tensor(seen), heads_[k], x), seen, heads_[k])
                  .contiguous();
    const float* klp = kl.data_ptr<float>();
    for (size_t u = 0; u < members.size(); ++u) {
      double mean = 0;
      for (int t = 0; t < S; ++t) mean += klp[static_cast<int64_t>(u) * S + t];
      for (const auto& [e, slot] : members[u]) g[e * K + k][slot] = static_cast<float>(mean / S);
    }
  }
  return gains;
}

}  // namespace m2as::envs
