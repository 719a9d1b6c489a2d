// The evaluation of docs/design.md#metrics.
#include "m2as/trainers/policy_evaluation.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numeric>

namespace m2as::trainers {

nlohmann::json stat_json(const Stat& s) {
  return nlohmann::json{
      {"mean", s.mean},
      {"sd", s.sd},
      {"ci95", std::isfinite(s.ci95) ? nlohmann::json{s.mean - s.ci95, s.mean + s.ci95} : nlohmann::json(nullptr)}};
}

double student_t975(int64_t dof) {
  static const double kTable[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                  2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                  2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof < 1) return std::nan("");
  if (dof <= 30) return kTable[dof - 1];
  // Cornish-Fisher expansion of t around the normal quantile z (Abramowitz & Stegun 26.7.5).
  const double z = 1.959963984540054, n = static_cast<double>(dof);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * n) + (5 * z5 + 16 * z3 + 3 * z) / (96 * n * n) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * n * n * n);
}

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  const auto n = static_cast<int64_t>(v.size());
  s.ci95 = n > 1 ? student_t975(n - 1) * s.sd / std::sqrt(static_cast<double>(n)) : std::nan("");
  return s;
}

torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold) {
  auto best = gains.amax(1);
  auto nop = actions.eq(I);
  auto chosen = gains.gather(1, actions.clamp_max(I - 1).unsqueeze(1)).squeeze(1);
  auto informative = best > threshold;
  return torch::where(informative, nop.logical_not() & (chosen >= ratio * best), nop);
}

torch::Tensor greedy_decisions(const torch::Tensor& scores, int64_t I, double threshold) {
  auto [best, arg] = scores.max(1);
  return torch::where(best > threshold, arg, torch::full_like(arg, I));
}

torch::Tensor reward_scores(const torch::Tensor& gains, const torch::Tensor& distance, double scale,
                            double travel_cost) {
  auto v = gains * scale - distance * travel_cost;
  return v.masked_fill(gains < 0, -std::numeric_limits<float>::infinity());
}

void EvaluationMetrics::on_step(const envs::PerceivedEnv& env, const RolloutStep& s) {
  if (!options_.decision_metrics()) {
    result_.decisions += s.rows.numel();
    return;
  }
  const int I = env.num_candidates();
  const double ratio = options_.mia_ratio(), threshold = options_.mia_threshold();
  auto count = [&](const torch::Tensor& scores, const torch::Tensor& actions) {
    return most_informative(scores, actions, I, ratio, threshold).sum().item<int64_t>();
  };
  const auto& o = env.options();
  auto rewards = reward_scores(s.belief_gain, s.decision.candidates.distance, o.reward_scale(), o.travel_cost());
  right_ += count(s.belief_gain, s.actions);
  right_reward_ += count(rewards, s.actions);
  if (options_.privileged_gains()) right_privileged_ += count(s.privileged_gain, s.actions);
  if (options_.gain_check()) {
    auto check = s.belief_gain_check;
    right_ceiling_ += count(s.belief_gain, greedy_decisions(check, I, threshold));
    auto check_rewards = reward_scores(check, s.decision.candidates.distance, o.reward_scale(), o.travel_cost());
    right_reward_ceiling_ += count(rewards, greedy_decisions(check_rewards, I, threshold));
  }
  result_.decisions += s.rows.numel();
}

void EvaluationMetrics::on_end(const envs::PerceivedEnv& env, int used) {
  for (int e = 0; e < used; ++e) {
    // Fraction of the world's PoIs whose final embedding the classifier assigns to their class.
    const auto pred = classifier_.predict(env.mu(e));
    const auto& objects = env.world(e).objects;
    int right = 0;
    for (size_t n = 0; n < objects.size(); ++n) right += pred[n].item<int64_t>() == objects[n].class_id;
    accuracy_.push_back(static_cast<double>(right) / static_cast<double>(objects.size()));
    path_.push_back(env.stats(e).path_length);
    observations_.push_back(env.stats(e).observations);
    return_.push_back(env.stats(e).team_return);
    outcomes_.push_back({env.seed(e), accuracy_.back(), path_.back(), observations_.back(), return_.back(), right,
                         static_cast<int64_t>(objects.size())});
  }
}

PolicyEvaluation EvaluationMetrics::result() const {
  PolicyEvaluation out = result_;
  out.episodes = static_cast<int64_t>(accuracy_.size());
  out.accuracy = stat_of(accuracy_);
  out.path_length = stat_of(path_);
  out.observations = stat_of(observations_);
  out.team_return = stat_of(return_);
  out.outcomes = outcomes_;
  const auto d = static_cast<double>(out.decisions);
  auto share = [&](int64_t right, bool measured) {
    return !measured ? std::nan("") : out.decisions > 0 ? static_cast<double>(right) / d : 0.0;
  };
  out.mia_accuracy = share(right_, options_.decision_metrics());
  out.mia_reward = share(right_reward_, options_.decision_metrics());
  const bool judged = options_.decision_metrics();
  out.mia_privileged = share(right_privileged_, judged && options_.privileged_gains());
  out.mia_ceiling = share(right_ceiling_, judged && options_.gain_check());
  out.mia_reward_ceiling = share(right_reward_ceiling_, judged && options_.gain_check());
  return out;
}

void DecisionRecorder::on_step(const envs::PerceivedEnv&, const RolloutStep& s) {
  state_.push_back(s.decision.input.state);
  modality_.push_back(s.decision.input.head.to(torch::kFloat).unsqueeze(1));
  mask_.push_back(s.decision.input.mask.to(torch::kFloat));
  gain_.push_back(s.belief_gain);
  check_.push_back(s.belief_gain_check);
  privileged_.push_back(s.privileged_gain);
  distance_.push_back(s.decision.candidates.distance);
  action_.push_back(s.actions);
}

data::Dataset DecisionRecorder::dataset() const {
  data::Dataset ds;
  const std::vector<std::pair<const char*, const std::vector<torch::Tensor>*>> fields{
      {"distance", &distance_},
      {"expected_gain", &gain_},
      {"expected_gain_check", &check_},
      {"expected_gain_privileged", &privileged_},
      {"mask", &mask_},
      {"modality", &modality_},
      {"state", &state_}};
  for (const auto& [name, parts] : fields) {
    if (parts->empty()) continue;
    ds.modalities.push_back(name);
    ds.inputs[name] = torch::cat(*parts).to(torch::kFloat).contiguous();
  }
  if (!action_.empty()) ds.labels = torch::cat(action_);
  return ds;
}

PolicyEvaluation evaluate_policy(envs::PerceivedEnv& env, agents::Policy& policy,
                                 const torch_modules::GaussianNaiveBayes& classifier, const EvaluationOptions& o,
                                 const std::vector<RolloutObserver*>& extra) {
  EvaluationMetrics metrics(policy.name(), classifier, o);
  std::vector<RolloutObserver*> observers{&metrics};
  observers.insert(observers.end(), extra.begin(), extra.end());
  play_episodes(env, policy, o.episodes(), o.seed(), observers);
  return metrics.result();
}

std::optional<double> excess_travel(const std::vector<PolicyEvaluation>& results, const PolicyEvaluation& r) {
  const PolicyEvaluation *sweep = nullptr, *clairvoyant = nullptr;
  for (const auto& e : results) {
    if (e.policy == "sweep") sweep = &e;
    if (e.policy == "clairvoyant") clairvoyant = &e;
  }
  if (!sweep || !clairvoyant) return std::nullopt;
  const double span = sweep->path_length.mean - clairvoyant->path_length.mean;
  if (span == 0.0) return std::nullopt;
  return (r.path_length.mean - clairvoyant->path_length.mean) / span;
}

std::string evaluation_episodes_csv(const std::vector<PolicyEvaluation>& results) {
  std::string csv = "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations\n";
  for (const auto& r : results)
    for (size_t i = 0; i < r.outcomes.size(); ++i) {
      const auto& o = r.outcomes[i];
      csv += fmt::format("{},{},{},{},{},{},{},{},{}\n", r.policy, i + 1, o.seed, o.team_return, o.accuracy, o.correct,
                         o.objects, o.path_length, o.observations);
    }
  return csv;
}

std::string evaluation_table(const std::vector<PolicyEvaluation>& results) {
  std::string t =
      "| policy | PoI accuracy | path length (m) | excess travel | observations | team return | "
      "most-informative actions: gain | reward | (privileged gains) | estimator agreement: gain / reward | "
      "decisions |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto share = [](double v) { return std::isnan(v) ? std::string("–") : fmt::format("{:.4f}", v); };
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    t += fmt::format(
        "| {} | {:.3f} ± {:.3f} | {:.2f} ± {:.2f} | {} | {:.2f} ± {:.2f} | {:.3f} ± {:.3f} | {} | {} | {} | {} / {} | "
        "{} |\n",
        r.policy, r.accuracy.mean, r.accuracy.sd, r.path_length.mean, r.path_length.sd,
        excess ? fmt::format("{:.3f}", *excess) : std::string("–"), r.observations.mean, r.observations.sd,
        r.team_return.mean, r.team_return.sd, share(r.mia_accuracy), share(r.mia_reward), share(r.mia_privileged),
        share(r.mia_ceiling), share(r.mia_reward_ceiling), r.decisions);
  }
  return t;
}

nlohmann::json evaluation_json(const std::vector<PolicyEvaluation>& results, const EvaluationOptions& o,
                               int oracle_samples) {
  const auto stat = stat_json;
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  nlohmann::json j;
  j["policies"] = nlohmann::json::object();
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    j["policies"][r.policy] = {{"episodes", r.episodes},
                               {"accuracy", stat(r.accuracy)},
                               {"path_length", stat(r.path_length)},
                               {"observations", stat(r.observations)},
                               {"team_return", stat(r.team_return)},
                               {"most_informative_action_accuracy", r.mia_accuracy},
                               {"most_informative_action_accuracy_privileged", number(r.mia_privileged)},
                               {"most_informative_action_accuracy_reward", r.mia_reward},
                               {"estimator_agreement", number(r.mia_ceiling)},
                               {"estimator_agreement_reward", number(r.mia_reward_ceiling)},
                               {"decisions", r.decisions},
                               {"excess_travel", excess ? nlohmann::json(*excess) : nlohmann::json(nullptr)}};
  }
  j["evaluation_seed"] = o.seed();
  j["mia_ratio"] = o.mia_ratio();
  j["mia_threshold"] = o.mia_threshold();
  j["oracle_samples"] = oracle_samples;
  j["gain_lattice"] = o.gain_lattice();
  return j;
}

}  // namespace m2as::trainers
