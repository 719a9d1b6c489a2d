// The evaluation of docs/design.md#metrics: the metrics observer, the decision recorder, the evaluator.
#include "m2as/trainers/evaluation/policy_evaluation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/decision_metrics.h"

namespace m2as::trainers {

void EvaluationMetrics::on_reset(const envs::PerceivedEnv& env, int) { information_.assign(env.num_envs(), 0.0); }

void EvaluationMetrics::on_step(const envs::PerceivedEnv& env, const RolloutStep& s) {
  const int K = env.num_robots();
  const auto info = s.result.class_information.contiguous();
  for (int64_t r = 0; r < info.numel(); ++r) information_.at(r / K) += info.data_ptr<float>()[r];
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

BeliefScores score_beliefs(const torch::Tensor& log_belief, const std::vector<int64_t>& truth) {
  const auto lp_t = log_belief.to(torch::kDouble).contiguous();
  if (lp_t.dim() != 2 || lp_t.size(0) != static_cast<int64_t>(truth.size()))
    throw Error(
        fmt::format("evaluation: {} class beliefs for {} PoIs", lp_t.dim() == 2 ? lp_t.size(0) : -1, truth.size()));
  const auto lp = lp_t.accessor<double, 2>();
  const int64_t C = lp_t.size(1);
  BeliefScores out;
  for (size_t n = 0; n < truth.size(); ++n) {
    const int64_t c_true = truth[n];
    if (c_true < 0 || c_true >= C)
      throw Error(fmt::format("evaluation: PoI {} is of class {} but the class belief knows {} classes", n, c_true, C));
    int64_t best = 0;
    for (int64_t c = 0; c < C; ++c) {
      if (lp[n][c] > lp[n][best]) best = c;
      const double p = std::exp(lp[n][c]), miss = p - (c == c_true ? 1.0 : 0.0);
      out.brier += miss * miss;
    }
    out.log_loss -= lp[n][c_true];
    out.confidence.push_back(std::exp(lp[n][best]));
    out.right.push_back(best == c_true);
    out.correct += best == c_true;
  }
  return out;
}

Calibration calibration_of(const std::vector<double>& confidence, const std::vector<bool>& right, int bins) {
  Calibration out;
  out.count.assign(bins, 0);
  std::vector<double> conf(bins, 0.0), hits(bins, 0.0);
  for (size_t i = 0; i < confidence.size(); ++i) {
    const int b = std::clamp(static_cast<int>(confidence[i] * bins), 0, bins - 1);
    out.count[b] += 1;
    conf[b] += confidence[i];
    hits[b] += right[i] ? 1.0 : 0.0;
  }
  const auto total = static_cast<double>(confidence.size());
  for (int b = 0; b < bins; ++b) {
    const auto n = static_cast<double>(out.count[b]);
    out.confidence.push_back(n > 0 ? conf[b] / n : std::nan(""));
    out.accuracy.push_back(n > 0 ? hits[b] / n : std::nan(""));
    if (n > 0) out.ece += n / total * std::abs(out.accuracy.back() - out.confidence.back());
  }
  return out;
}

void EvaluationMetrics::on_end(const envs::PerceivedEnv& env, int used) {
  for (int e = 0; e < used; ++e) {
    // The final class beliefs (without a class belief: the joint classifier's posteriors on the final embeddings).
    const auto belief = env.class_log_belief(e);
    const auto log_p = belief.defined() ? belief
                                        : torch::log_softmax(classifier_.joint_log_likelihood(env.mu(e)), 1)
                                              .clamp_min(std::log(1e-15));  // a classifier's 0 as a finite loss
    const auto& objects = env.world(e).objects;
    std::vector<int64_t> truth;
    for (const auto& object : objects) truth.push_back(object.class_id);
    const auto scores = score_beliefs(log_p, truth);
    confidence_.insert(confidence_.end(), scores.confidence.begin(), scores.confidence.end());
    right_poi_.insert(right_poi_.end(), scores.right.begin(), scores.right.end());
    const auto joint = classifier_.predict(env.mu(e)).contiguous();
    int64_t joint_right = 0;
    for (size_t n = 0; n < truth.size(); ++n) joint_right += joint.data_ptr<int64_t>()[n] == truth[n];
    const auto N = static_cast<double>(objects.size());
    EpisodeOutcome o;
    o.seed = env.seed(e);
    o.objects = static_cast<int64_t>(objects.size());
    o.correct = scores.correct;
    o.accuracy = static_cast<double>(scores.correct) / N;
    o.joint_accuracy = static_cast<double>(joint_right) / N;
    o.log_loss = scores.log_loss / N;
    o.brier = scores.brier / N;
    o.class_information = information_.at(e) / N;
    o.path_length = env.stats(e).path_length;
    o.observations = env.stats(e).observations;
    o.team_return = env.stats(e).team_return;
    o.observations_by_class.assign(env.world(e).classes.size(), 0);
    o.pois_by_class.assign(env.world(e).classes.size(), 0);
    for (size_t n = 0; n < truth.size(); ++n) {
      o.observations_by_class.at(truth[n]) += __builtin_popcountll(static_cast<uint64_t>(env.observed(e)[n]));
      o.pois_by_class.at(truth[n]) += 1;
    }
    outcomes_.push_back(o);
  }
}

PolicyEvaluation EvaluationMetrics::result() const {
  PolicyEvaluation out = result_;
  out.episodes = static_cast<int64_t>(outcomes_.size());
  auto column = [&](double EpisodeOutcome::*field) {
    std::vector<double> v;
    for (const auto& o : outcomes_) v.push_back(o.*field);
    return stat_of(v);
  };
  out.accuracy = column(&EpisodeOutcome::accuracy);
  out.path_length = column(&EpisodeOutcome::path_length);
  out.observations = column(&EpisodeOutcome::observations);
  out.team_return = column(&EpisodeOutcome::team_return);
  out.joint_accuracy = column(&EpisodeOutcome::joint_accuracy);
  out.log_loss = column(&EpisodeOutcome::log_loss);
  out.brier = column(&EpisodeOutcome::brier);
  out.class_information = column(&EpisodeOutcome::class_information);
  out.calibration = calibration_of(confidence_, right_poi_);
  std::vector<double> seen, pois;
  for (const auto& o : outcomes_)
    for (size_t c = 0; c < o.pois_by_class.size(); ++c) {
      if (seen.size() <= c) seen.resize(c + 1, 0.0), pois.resize(c + 1, 0.0);
      seen[c] += static_cast<double>(o.observations_by_class[c]);
      pois[c] += static_cast<double>(o.pois_by_class[c]);
    }
  for (size_t c = 0; c < seen.size(); ++c)
    out.observations_per_poi.push_back(pois[c] > 0 ? seen[c] / pois[c] : std::nan(""));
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
  RolloutTimes times;
  play_episodes(env, policy, o.episodes(), o.seed(), observers, &times);
  auto out = metrics.result();
  out.decision_ms = out.decisions > 0 ? 1000.0 * times.policy / static_cast<double>(out.decisions) : 0.0;
  return out;
}

}  // namespace m2as::trainers
