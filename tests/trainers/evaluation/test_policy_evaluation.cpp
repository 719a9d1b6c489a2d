// Tests of trainers/evaluation/src/policy_evaluation.cpp: the most-informative-action rule by hand (a near-best
// candidate is right, NOP is right only when nothing is informative, padding does not count) and the
// excess travel between sweep and clairvoyant, in the table and the JSON; the reward variant and
// greedy decisions on scores; the final beliefs' accuracy, log-loss, Brier score and calibration by hand.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/decision_metrics.h"
#include "m2as/trainers/evaluation/evaluation_report.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"

using namespace m2as;
using namespace m2as::trainers;

namespace {

// An evaluation holding only its episodes (what the paired comparisons read).
PolicyEvaluation eval(const std::string& name, std::vector<EpisodeOutcome> outcomes) {
  PolicyEvaluation e;
  e.policy = name;
  e.outcomes = std::move(outcomes);
  return e;
}

}  // namespace

TEST(MostInformative, RuleByHand) {
  // Row 0: best 10, chosen 9.6 (>= 0.95 · 10): right. Row 1: chosen 9 < 9.5: wrong.
  // Row 2: nothing above the threshold, NOP chosen: right. Row 3: same gains, a candidate
  // chosen: wrong. Row 4: NOP although a candidate is informative: wrong. Row 5: padding (−1).
  auto gains = torch::tensor({{10.f, 9.6f, -1.f},
                              {10.f, 9.f, 1.f},
                              {0.05f, 0.01f, -1.f},
                              {0.05f, 0.01f, -1.f},
                              {2.f, 0.f, -1.f},
                              {3.f, -1.f, -1.f}});
  auto actions = torch::tensor({1, 1, 3, 0, 3, 0}, torch::kLong);
  auto right = most_informative(gains, actions, 3, 0.95, 0.1);
  EXPECT_TRUE(torch::equal(right, torch::tensor({true, false, true, false, false, true})));
}

TEST(ExcessTravel, SweepIsOneClairvoyantZeroByHandAndAbsentWithoutBoth) {
  auto eval = [](const std::string& name, double path) {
    PolicyEvaluation e;
    e.policy = name;
    e.path_length.mean = path;
    return e;
  };
  const std::vector<PolicyEvaluation> all{eval("dqn", 71.0), eval("sweep", 62.0), eval("clairvoyant", 34.0)};
  // (71 − 34) / (62 − 34) = 37 / 28.
  EXPECT_DOUBLE_EQ(*excess_travel(all, all[0]), 37.0 / 28.0);
  EXPECT_DOUBLE_EQ(*excess_travel(all, all[1]), 1.0);
  EXPECT_DOUBLE_EQ(*excess_travel(all, all[2]), 0.0);
  const std::vector<PolicyEvaluation> no_clairvoyant{all[0], all[1]};
  EXPECT_FALSE(excess_travel(no_clairvoyant, all[0]).has_value());
  const std::vector<PolicyEvaluation> equal{eval("sweep", 40.0), eval("clairvoyant", 40.0)};
  EXPECT_FALSE(excess_travel(equal, equal[0]).has_value());
  // The table and the JSON carry it (a dash and null without both ends).
  const auto table = evaluation_table(all);
  EXPECT_NE(table.find("| excess travel |"), std::string::npos);
  EXPECT_NE(table.find("| 71.00 ± 0.00 | 1.321 |"), std::string::npos) << table;
  EXPECT_NE(evaluation_table(no_clairvoyant).find("| 71.00 ± 0.00 | – |"), std::string::npos);
  const auto json = evaluation_json(all, EvaluationOptions(), 16);
  EXPECT_DOUBLE_EQ(json["policies"]["dqn"]["excess_travel"].get<double>(), 37.0 / 28.0);
  EXPECT_TRUE(evaluation_json(no_clairvoyant, EvaluationOptions(), 16)["policies"]["dqn"]["excess_travel"].is_null());
}

TEST(MostInformative, RewardScoresAndGreedyDecisionsByHand) {
  // scale 2, λ 0.5: values 2 · gain − 0.5 · D; padding (gain < 0) is −inf.
  auto gains = torch::tensor({{1.f, 0.5f, -1.f}, {0.02f, 0.01f, 0.f}});
  auto distance = torch::tensor({{1.f, 0.2f, 0.f}, {0.1f, 0.f, 0.3f}});
  auto v = reward_scores(gains, distance, 2.0, 0.5);
  EXPECT_FLOAT_EQ(v[0][0].item<float>(), 1.5f);
  EXPECT_FLOAT_EQ(v[0][1].item<float>(), 0.9f);
  EXPECT_TRUE(std::isinf(v[0][2].item<float>()) && v[0][2].item<float>() < 0);
  EXPECT_FLOAT_EQ(v[1][2].item<float>(), -0.15f);
  // Greedy: the best candidate, or NOP (3) when nothing exceeds the threshold 0.1.
  EXPECT_TRUE(torch::equal(greedy_decisions(v, 3, 0.1), torch::tensor({0, 3}, torch::kLong)));
  // The reward variant can disagree with the gain variant: a far candidate of the best gain.
  auto far = torch::tensor({{1.f, 0.9f}}), d = torch::tensor({{1.f, 0.f}});
  const auto chosen = torch::tensor({1}, torch::kLong);
  EXPECT_FALSE(most_informative(far, chosen, 2, 0.95, 0.1).item<bool>());
  EXPECT_TRUE(most_informative(reward_scores(far, d, 1.0, 0.5), chosen, 2, 0.95, 0.1).item<bool>());
}

TEST(EvaluationStats, StudentQuantilesAndTheConfidenceIntervalByHand) {
  // Tables of t(0.975): 12.706 (1), 2.228 (10), 2.042 (30), 2.000 (60), 1.980 (120), 1.960 (inf).
  EXPECT_DOUBLE_EQ(student_t975(1), 12.706);
  EXPECT_DOUBLE_EQ(student_t975(10), 2.228);
  EXPECT_DOUBLE_EQ(student_t975(30), 2.042);
  EXPECT_NEAR(student_t975(31), 2.040, 1e-3);
  EXPECT_NEAR(student_t975(60), 2.000, 1e-3);
  EXPECT_NEAR(student_t975(120), 1.980, 1e-3);
  EXPECT_NEAR(student_t975(1000000), 1.960, 1e-3);
  EXPECT_TRUE(std::isnan(student_t975(0)));
  // {1, 2, 3, 4}: mean 2.5, sd sqrt(5/3), half width 3.182 · sd / 2.
  const Stat s = stat_of({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_NEAR(s.ci95, 3.182 * std::sqrt(5.0 / 3.0) / 2.0, 1e-12);
  EXPECT_TRUE(std::isnan(stat_of({7}).ci95));  // one episode: no interval
}

TEST(EvaluationStats, EpisodeRowsAsCsv) {
  PolicyEvaluation a;
  a.policy = "sweep";
  a.outcomes = {{1000000000, 0.75, 3.5, 4, 1.25, 3, 4, 0.5, 0.25, 0.125, 1.5},
                {1000000001, 1.0, 2.0, 5, 2.5, 4, 4, 1.0, 0.0625, 0.03125, 1.25}};
  EXPECT_EQ(evaluation_episodes_csv({a}),
            "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations,joint_accuracy,"
            "log_loss,brier,class_information\n"
            "sweep,1,1000000000,1.25,0.75,3,4,3.5,4,0.5,0.25,0.125,1.5\n"
            "sweep,2,1000000001,2.5,1,4,4,2,5,1,0.0625,0.03125,1.25\n");
}

TEST(PairedComparisons, DifferencesOnTheSameEpisodesByHand) {
  // Three episodes; dqn is 0.1 more accurate and 5 m shorter in every one, its observations differ by −1, +1, 0 and
  // its return by a constant 0.5.
  const std::vector<PolicyEvaluation> results{
      eval("sweep", {{7, 0.8, 60, 24, 2.0}, {8, 0.7, 62, 24, 2.5}, {9, 0.9, 58, 24, 1.5}}),
      eval("dqn", {{7, 0.9, 55, 23, 2.5}, {8, 0.8, 57, 25, 3.0}, {9, 1.0, 53, 24, 2.0}})};
  const auto paired = paired_comparisons(results, "dqn", 2000);
  ASSERT_EQ(paired.size(), 1u);
  EXPECT_EQ(paired[0].policy, "sweep");
  ASSERT_EQ(paired[0].differences.size(), kPairedMetrics.size());
  EXPECT_NEAR(paired[0].differences[0].mean, 0.1, 1e-12);
  EXPECT_NEAR(paired[0].differences[0].low, 0.1, 1e-12);
  EXPECT_NEAR(paired[0].differences[1].high, -5.0, 1e-12);
  EXPECT_NEAR(paired[0].differences[2].mean, 0.0, 1e-12);
  EXPECT_LT(paired[0].differences[2].low, 0.0);  // −1, +1, 0: the interval holds 0
  const auto text = paired_sentences(paired);
  EXPECT_NE(text.find("- dqn − sweep: accuracy +0.100 [+0.100, +0.100], path -5.00 m [-5.00, -5.00], observations "
                      "+0.00 ["),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("; shown: accuracy, path, return; not shown: observations"), std::string::npos) << text;
  const auto json = paired_json(paired, 2000);
  EXPECT_EQ(json["reference"], "dqn");
  EXPECT_EQ(json["policies"]["sweep"]["path_length"]["ci95"][0].get<double>(), paired[0].differences[1].low);
  EXPECT_FALSE(json["policies"]["sweep"]["observations"]["shown"].get<bool>());
  // Another episode order, or an unknown reference, is refused.
  auto shifted = results;
  shifted[0].outcomes[2].seed = 10;
  EXPECT_THROW(paired_comparisons(shifted, "dqn"), m2as::Error);
  EXPECT_THROW(paired_comparisons(results, "greedy"), m2as::Error);
}

TEST(BeliefScores, AccuracyLogLossAndBrierByHand) {
  // PoI 0: (0.7, 0.2, 0.1), class 0: right, −log 0.7, (0.3² + 0.2² + 0.1²). PoI 1: (0.5, 0.25, 0.25), class 2: wrong,
  // −log 0.25, (0.5² + 0.25² + 0.75²).
  const auto lb = torch::log(torch::tensor({{0.7, 0.2, 0.1}, {0.5, 0.25, 0.25}}, torch::kDouble));
  const auto s = score_beliefs(lb, {0, 2});
  EXPECT_EQ(s.correct, 1);
  EXPECT_NEAR(s.log_loss, -std::log(0.7) - std::log(0.25), 1e-12);
  EXPECT_NEAR(s.brier, 0.09 + 0.04 + 0.01 + 0.25 + 0.0625 + 0.5625, 1e-12);
  EXPECT_NEAR(s.confidence[0], 0.7, 1e-12);
  EXPECT_NEAR(s.confidence[1], 0.5, 1e-12);
  EXPECT_EQ(s.right, (std::vector<bool>{true, false}));
  EXPECT_THROW(score_beliefs(lb, {0, 3}), Error);  // a class the belief does not know
  EXPECT_THROW(score_beliefs(lb, {0}), Error);     // one class per PoI
}

TEST(BeliefScores, CalibrationErrorAndBinsByHand) {
  // Bin 9 ([0.9, 1]): 0.95, 0.95, 0.95, 0.95 with 3 right: conf 0.95, acc 0.75. Bin 5: 0.55, 0.55 with 1 right:
  // conf 0.55, acc 0.5. ECE = 4/6 · 0.2 + 2/6 · 0.05. A confidence of exactly 1 falls in the last bin.
  const auto c = calibration_of({0.95, 0.95, 0.95, 0.95, 0.55, 0.55}, {true, true, true, false, true, false});
  EXPECT_EQ(c.count, (std::vector<int64_t>{0, 0, 0, 0, 0, 2, 0, 0, 0, 4}));
  EXPECT_NEAR(c.confidence[9], 0.95, 1e-12);
  EXPECT_NEAR(c.accuracy[9], 0.75, 1e-12);
  EXPECT_NEAR(c.accuracy[5], 0.5, 1e-12);
  EXPECT_TRUE(std::isnan(c.accuracy[0]));
  EXPECT_NEAR(c.ece, 4.0 / 6 * 0.2 + 2.0 / 6 * 0.05, 1e-12);
  EXPECT_EQ(calibration_of({1.0}, {true}).count[9], 1);
  EXPECT_NEAR(calibration_of({1.0}, {true}).ece, 0.0, 1e-15);  // certain and right: calibrated
}

TEST(PairedComparisons, PooledOverRunsByHandAndThroughTheEpisodeFile) {
  // Run 1: dqn 0.1 more accurate on both episodes; run 2: 0.3 on its three. Pooled: the mean of the five pairs,
  // (2 · 0.1 + 3 · 0.3) / 5 = 0.22; every resample lies between the runs' own differences.
  const std::vector<std::vector<PolicyEvaluation>> runs{
      {eval("dqn", {{1, 0.9, 50, 20, 2}, {2, 0.8, 50, 20, 2}}),
       eval("tour", {{1, 0.8, 55, 24, 2}, {2, 0.7, 55, 24, 2}})},
      {eval("tour", {{1, 0.5, 60, 24, 2}, {2, 0.5, 60, 24, 2}, {3, 0.6, 60, 24, 2}}),
       eval("dqn", {{1, 0.8, 50, 20, 2}, {2, 0.8, 50, 20, 2}, {3, 0.9, 50, 20, 2}})}};
  const auto pooled = pooled_comparisons(runs, "dqn", 2000);
  ASSERT_EQ(pooled.size(), 1u);
  EXPECT_EQ(pooled[0].policy, "tour");
  EXPECT_NEAR(pooled[0].differences[0].mean, 0.22, 1e-12);
  EXPECT_GE(pooled[0].differences[0].low, 0.1 - 1e-12);
  EXPECT_LE(pooled[0].differences[0].high, 0.3 + 1e-12);
  EXPECT_LT(pooled[0].differences[0].low, 0.2);  // the runs differ: the interval is wide
  EXPECT_NEAR(pooled[0].differences[1].mean, (2 * -5.0 + 3 * -10.0) / 5, 1e-12);
  // A run without the reference, or with episodes that differ, is refused.
  EXPECT_THROW(pooled_comparisons({{runs[0][1]}, runs[1]}, "dqn"), Error);
  auto shifted = runs;
  shifted[1][0].outcomes[2].seed = 4;
  EXPECT_THROW(pooled_comparisons(shifted, "dqn"), Error);
  // The per-episode file reads back what it was written from.
  const auto path = std::string(::testing::TempDir()) + "pooled_episodes.csv";
  {
    std::ofstream out(path);
    out << evaluation_episodes_csv(runs[1]);
  }
  const auto back = read_evaluation_episodes(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].policy, "dqn");
  ASSERT_EQ(back[1].outcomes.size(), 3u);
  EXPECT_EQ(back[1].outcomes[2].seed, 3u);
  EXPECT_DOUBLE_EQ(back[1].outcomes[2].accuracy, 0.9);
  {
    std::ofstream out(path);
    out << "policy,seed,accuracy\ndqn,1,0.5\n";
  }
  EXPECT_THROW(read_evaluation_episodes(path), Error);  // columns missing
}
