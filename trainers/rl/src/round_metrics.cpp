// A training round's figures (docs/design.md#dqn, #run-folders).
#include "m2as/trainers/rl/round_metrics.h"

#include <algorithm>

namespace m2as::trainers {

RoundTotals round_totals(const envs::PerceivedEnv& env, const LearningSums& learning, int64_t transitions) {
  RoundTotals t;
  for (int e = 0; e < env.num_envs(); ++e) {
    t.team_return += env.stats(e).team_return;
    t.observations += static_cast<double>(env.stats(e).observations);
    t.path_length += env.stats(e).path_length;
  }
  t.joint_steps = static_cast<double>(learning.steps * env.num_envs());
  t.transitions = static_cast<double>(transitions);
  t.loss = learning.loss;
  t.mean_q = learning.mean_q;
  t.mean_abs_td = learning.mean_abs_td;
  t.reward_loss = learning.reward_loss;
  t.grad_norm = learning.grad_norm;
  t.icm_loss = learning.icm_loss;
  t.icm_inverse_loss = learning.icm_inverse_loss;
  t.icm_forward_loss = learning.icm_forward_loss;
  t.intrinsic_return = learning.intrinsic_return;
  return t;
}

RoundTotals reduce_round_totals(ProcessGroup& group, RoundTotals totals) {
  if (!group.distributed()) return totals;
  std::vector<double> values;
  totals.for_each_field([&](double& v) { values.push_back(v); });
  auto reduced = torch::tensor(values, torch::kDouble);
  group.allreduce_sum({reduced});
  const double* sum = reduced.data_ptr<double>();
  totals.for_each_field([&](double& v) { v = *sum++; });
  return totals;
}

RoundEvaluation RoundEvaluation::of(const PolicyEvaluation& ev) {
  RoundEvaluation r;
  r.team_return = ev.team_return.mean;
  r.team_return_ci95 = ev.team_return.ci95;
  r.accuracy = ev.accuracy.mean;
  r.path_length = ev.path_length.mean;
  r.observations = ev.observations.mean;
  r.mia_accuracy = ev.mia_accuracy;
  r.mia_reward = ev.mia_reward;
  return r;
}

RoundMetrics RoundMetrics::of(const RoundTotals& all, int64_t round, int64_t worlds, int64_t updates, int world_size) {
  RoundMetrics m;
  m.round = round;
  m.transitions = static_cast<int64_t>(all.transitions);
  const double w = static_cast<double>(worlds);
  m.train_return = all.team_return / w;
  m.train_observations = all.observations / w;
  m.train_path_length = all.path_length / w;
  if (updates > 0) {
    const double rows = static_cast<double>(std::max<int64_t>(updates, 1) * world_size);
    m.learning = UpdateMeans{all.loss / rows,
                             all.reward_loss / rows,
                             all.grad_norm / rows,
                             all.mean_q / rows,
                             all.mean_abs_td / rows,
                             all.icm_loss / rows,
                             all.icm_inverse_loss / rows,
                             all.icm_forward_loss / rows,
                             all.intrinsic_return / rows};
  }
  return m;
}

CsvRow RoundMetrics::row() const {
  const auto d = [](auto v) { return std::optional<double>(static_cast<double>(v)); };
  const auto learnt = [&](double UpdateMeans::*f) {
    return learning ? std::optional<double>((*learning).*f) : std::nullopt;
  };
  const auto evaluated = [&](double RoundEvaluation::*f) {
    return evaluation ? std::optional<double>((*evaluation).*f) : std::nullopt;
  };
  CsvRow row{{"round", d(round)},
             {"episodes", d(episodes)},
             {"transitions", d(transitions)},
             {"updates", d(updates)},
             {"epsilon", epsilon},
             {"seconds", seconds},
             {"seconds_worlds", times.worlds},
             {"seconds_acting", times.decide},
             {"seconds_env", times.env_step},
             {"seconds_learning", times.observers},
             {"seconds_evaluation", seconds_evaluation},
             {"steps_per_second", steps_per_second},
             {"train_return", train_return},
             {"train_observations", train_observations},
             {"train_path_length", train_path_length},
             {"loss", learnt(&UpdateMeans::loss)},
             {"reward_loss", learnt(&UpdateMeans::reward_loss)},
             {"grad_norm", learnt(&UpdateMeans::grad_norm)},
             {"mean_q", learnt(&UpdateMeans::mean_q)},
             {"mean_abs_td", learnt(&UpdateMeans::mean_abs_td)},
             {"eval_return", evaluated(&RoundEvaluation::team_return)},
             {"eval_return_ci95", evaluated(&RoundEvaluation::team_return_ci95)},
             {"eval_accuracy", evaluated(&RoundEvaluation::accuracy)},
             {"eval_path_length", evaluated(&RoundEvaluation::path_length)},
             {"eval_observations", evaluated(&RoundEvaluation::observations)},
             {"eval_mia_accuracy", evaluated(&RoundEvaluation::mia_accuracy)},
             {"eval_mia_reward", evaluated(&RoundEvaluation::mia_reward)}};
  if (!curiosity) return row;
  const auto probed = [&](double CuriosityProbe::*f) {
    return probe ? std::optional<double>((*probe).*f) : std::nullopt;
  };
  row.insert(row.end(), {{"icm_loss", learnt(&UpdateMeans::icm_loss)},
                         {"icm_inverse_loss", learnt(&UpdateMeans::icm_inverse_loss)},
                         {"icm_forward_loss", learnt(&UpdateMeans::icm_forward_loss)},
                         {"intrinsic_return", learnt(&UpdateMeans::intrinsic_return)},
                         {"probe_icm_reward", probed(&CuriosityProbe::icm_reward)},
                         {"probe_icm_reward_used", probed(&CuriosityProbe::icm_reward_used)},
                         {"probe_class_information", probed(&CuriosityProbe::class_information)}});
  return row;
}

std::vector<std::string> RoundMetrics::header(bool curiosity) {
  RoundMetrics m;
  m.curiosity = curiosity;
  return csv_header(m.row());
}

std::vector<std::pair<std::string, double>> RoundMetrics::progress_fields() const {
  std::vector<std::pair<std::string, double>> fields{{"eps", epsilon}, {"return", train_return}};
  if (evaluation) {
    fields.emplace_back("eval_return", evaluation->team_return);
    fields.emplace_back("eval_acc", evaluation->accuracy);
    fields.emplace_back("eval_mia", evaluation->mia_accuracy);
  }
  if (learning) fields.emplace_back("loss", learning->loss);
  return fields;
}

}  // namespace m2as::trainers
