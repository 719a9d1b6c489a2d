// The evaluation of docs/design.md#metrics: the metrics observer, the decision recorder, the evaluator.
#include "m2as/trainers/evaluation/policy_evaluation.h"

#include <cmath>

#include "m2as/trainers/evaluation/decision_metrics.h"

namespace m2as::trainers {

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

}  // namespace m2as::trainers
