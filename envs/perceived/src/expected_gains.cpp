// The expected information gains of docs/design.md#expected-gains: for every candidate of every active robot, the mean
// gain of S simulated observations (privileged: read from the simulator; belief: decoded from the agent's own belief,
// with common random numbers or the lattice rule), each fused as a step would fuse it (PerceivedEnv::fuse_rows).
#include <ATen/CPUGeneratorImpl.h>

#include <string>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>

#include "episode_streams.h"
#include "m2as/core/error.h"
#include "m2as/envs/perceived/lattice.h"
#include "m2as/envs/perceived/perceived_env.h"

namespace m2as::envs {

// The rows of one robot index's simulated observations: S rows per group, each group one candidate's belief (with the
// lattice rule, every candidate of the same belief: the members).
struct PerceivedEnv::GainGroups {
  FusionRows rows;
  std::vector<float> readings;                            // privileged: the S readings of each group, row-major
  std::vector<std::vector<std::pair<int, int>>> members;  // per group: the (world, slot)s its gain is
};

torch::Tensor PerceivedEnv::expected_gains(GainEstimate estimate, uint64_t draws, int lattice) {
  auto gains = torch::full({num_envs() * num_robots_, options_.candidates()}, -1.0f);
  for (int k = 0; k < num_robots_; ++k) robot_gains(k, estimate, draws, lattice, gains);
  return gains;
}

void PerceivedEnv::robot_gains(int k, GainEstimate estimate, uint64_t draws, int lattice, torch::Tensor& gains) {
  torch::NoGradGuard no_grad;
  const bool rule = lattice > 0 && estimate == GainEstimate::kBelief;
  const torch::Tensor rule_nodes = rule ? lattice_nodes(lattice, draws) : torch::Tensor();  // float [S, 2]
  const int K = num_robots_;
  const int S = rule ? lattice : options_.oracle_samples();
  if (options_.reward_measure() == RewardMeasure::kClassKl)
    return class_gains(k, estimate, draws, S, rule_nodes, gains);
  auto g = gains.accessor<float, 2>();
  const GainGroups groups = gain_groups(k, estimate, draws, S, rule);
  if (groups.rows.env.empty()) return;
  const auto fused = estimate == GainEstimate::kPrivileged
                         ? fuse_rows(groups.rows, heads_[k], groups.readings)
                         : fuse_rows(groups.rows, heads_[k], [&](const torch_modules::Gaussian& before) {
                             return belief_readings(k, before, groups.rows, S, draws, rule_nodes);
                           });
  // A group's gain: the mean of its S rows'.
  const float* gain = fused.gain.data_ptr<float>();
  for (size_t u = 0; u < groups.members.size(); ++u) {
    double mean = 0;
    for (int t = 0; t < S; ++t) mean += gain[static_cast<int64_t>(u) * S + t];
    for (const auto& [e, slot] : groups.members[u]) g[e * K + k][slot] = static_cast<float>(mean / S);
  }
}

// class_kl: privileged, the mean class information of S simulated real readings per candidate; belief, the class
// filter's expected information (its mutual information with the next reading) at S nodes per class, the lattice
// rule's or, per world, S standard-normal draws shared by its candidates (common random numbers).
void PerceivedEnv::class_gains(int k, GainEstimate estimate, uint64_t draws, int S, const torch::Tensor& rule_nodes,
                               torch::Tensor& gains) {
  const int K = num_robots_;
  auto g = gains.accessor<float, 2>();
  if (estimate == GainEstimate::kPrivileged) {
    const GainGroups groups = gain_groups(k, estimate, draws, S, /*rule=*/false);
    if (groups.rows.env.empty()) return;
    const auto R = static_cast<int64_t>(groups.members.size());
    auto env = torch::tensor(groups.rows.env).slice(0, 0, R * S, S), object = torch::tensor(groups.rows.object);
    object = object.slice(0, 0, R * S, S);
    auto x = torch::from_blob(const_cast<float*>(groups.readings.data()),
                              {R * S, static_cast<int64_t>(groups.readings.size()) / (R * S)});
    const auto info = class_update(env, object, heads_[k], x, S).second.view({R, S}).mean(1).contiguous();
    const double* p = info.data_ptr<double>();
    for (int64_t u = 0; u < R; ++u)
      for (const auto& [e, slot] : groups.members[u]) g[e * K + k][slot] = static_cast<float>(p[u]);
    return;
  }
  std::vector<int64_t> env, object, slot;
  std::vector<torch::Tensor> nodes;
  for (int e = 0; e < num_envs(); ++e) {
    const auto& s = envs_[e];
    if (s.done || !s.active[k]) continue;
    torch::Tensor world_nodes = rule_nodes;
    if (!world_nodes.defined()) {
      auto gen = at::make_generator<at::CPUGeneratorImpl>(
          streams::gain_stream(s.seed, streams::kBeliefGains, s.stats.steps, k, 0, draws));
      world_nodes = at::randn({S, latent_dim_}, gen);
    }
    for (size_t i = 0; i < s.candidates[k].size(); ++i) {
      env.push_back(e);
      object.push_back(s.candidates[k][i]);
      slot.push_back(static_cast<int64_t>(i));
      if (!rule_nodes.defined()) nodes.push_back(world_nodes);
    }
  }
  if (env.empty()) return;
  const auto lb =
      log_belief_.defined() ? log_belief_.index({torch::tensor(env), torch::tensor(object)}) : torch::Tensor();
  if (!lb.defined())
    throw Error("perceived environment: reward_measure class_kl needs a class belief (set_class_belief)");
  const auto info = belief_.expected_information(lb, heads_[k], rule_nodes.defined() ? rule_nodes : torch::stack(nodes))
                        .to(torch::kFloat)
                        .contiguous();
  const float* p = info.data_ptr<float>();
  for (size_t j = 0; j < env.size(); ++j) g[env[j] * K + k][slot[j]] = p[j];
}

// The lattice rule's S nodes, float [S, 2], shifted by the shift `draws` names.
torch::Tensor PerceivedEnv::lattice_nodes(int lattice, uint64_t draws) const {
  if (latent_dim_ != 2)
    throw Error(
        fmt::format("perceived environment: the lattice rule of the belief gains is for 2-D latent spaces, "
                    "this M2VAE's has {} dimensions (use random draws: evaluate.gain_lattice: 0)",
                    latent_dim_));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(streams::kLatticeShift, draws));
  return lattice_normal(lattice, at::rand({2}, gen, torch::kDouble)).to(torch::kFloat);
}

// Robot k's candidates in every world, S rows each, and (privileged) their simulated readings. With the lattice rule
// a gain depends only on the belief (μ, log σ², visits) and the modality, so equal beliefs (e.g. every PoI nobody has
// seen) share one group.
PerceivedEnv::GainGroups PerceivedEnv::gain_groups(int k, GainEstimate estimate, uint64_t draws, int S,
                                                   bool rule) const {
  GainGroups out;
  std::unordered_map<std::string, size_t> group_of;
  TORCH_INTERNAL_ASSERT(mu_.is_contiguous() && logvar_.is_contiguous());
  const float* mup = mu_.data_ptr<float>();
  const float* lvp = logvar_.data_ptr<float>();
  const int64_t N = mu_.size(1), D = latent_dim_;
  for (int e = 0; e < num_envs(); ++e) {
    const auto& s = envs_[e];
    if (s.done || !s.active[k]) continue;
    for (size_t i = 0; i < s.candidates[k].size(); ++i) {
      const int n = s.candidates[k][i];
      if (rule) {
        std::string key(reinterpret_cast<const char*>(mup + (e * N + n) * D), D * sizeof(float));
        key.append(reinterpret_cast<const char*>(lvp + (e * N + n) * D), D * sizeof(float));
        key.append(reinterpret_cast<const char*>(&s.observed[n]), sizeof(s.observed[n]));
        const auto [it, fresh] = group_of.emplace(std::move(key), out.members.size());
        if (!fresh) {
          out.members[it->second].emplace_back(e, static_cast<int>(i));
          continue;
        }
      }
      out.members.push_back({{e, static_cast<int>(i)}});
      if (estimate == GainEstimate::kPrivileged) {
        // Its own stream per (episode, step, robot, object): the world's stream is untouched.
        Rng sim(streams::gain_stream(s.seed, streams::kPrivilegedGains, s.stats.steps, k, n, draws));
        // observe_by_robot's draws, with the path to the object descended once for all S.
        const auto stop = approach_pose(s.world, s.world.robots[k].pose.position, n);
        if (!stop) throw Error(fmt::format("perceived environment: object {} became unreachable", n));
        const Pose2 view = observation_pose(s.world, n, stop->position);
        const Modality modality = s.world.robots[k].modality;
        for (int j = 0; j < S; ++j) {
          const auto obs = observe_from(s.world, modality, perturb_pose(view, s.world.observation, sim), sim);
          out.readings.insert(out.readings.end(), obs.reading.begin(), obs.reading.end());
        }
      }
      out.rows.env.insert(out.rows.env.end(), S, e);
      out.rows.object.insert(out.rows.object.end(), S, n);
    }
  }
  return out;
}

// The belief's simulated readings x̂_j = dec_m(μ + σ ⊙ ε_j), float [R, x], for rows in groups of S. Common random
// numbers: in a world, draw j is the same ε_j for every candidate of robot k (or the lattice rule's node j).
torch::Tensor PerceivedEnv::belief_readings(int k, const torch_modules::Gaussian& before, const FusionRows& rows, int S,
                                            uint64_t draws, const torch::Tensor& rule_nodes) {
  std::vector<torch::Tensor> eps;
  int last_env = -1;
  torch::Tensor env_eps;
  for (size_t j = 0; j < rows.env.size(); j += S) {
    const int e = static_cast<int>(rows.env[j]);
    if (rule_nodes.defined()) {
      env_eps = rule_nodes;
    } else if (e != last_env) {
      const uint64_t stream =
          streams::gain_stream(envs_[e].seed, streams::kBeliefGains, envs_[e].stats.steps, k, 0, draws);
      auto gen = at::make_generator<at::CPUGeneratorImpl>(stream);
      env_eps = at::randn({S, latent_dim_}, gen);
      last_env = e;
    }
    eps.push_back(env_eps);
  }
  return vae_->decode(heads_[k], before.mu + (0.5 * before.logvar).exp() * torch::cat(eps));
}

}  // namespace m2as::envs
