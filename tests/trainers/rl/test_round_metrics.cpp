// Tests of trainers/rl/src/round_metrics.cpp, a training round as metrics.csv holds it
// (docs/design.md#dqn, #run-folders): the header in docs/run_folders.md's order, means from totals by hand,
// empty cells for what a round did not have, the reduction by field and the progress fields.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "m2as/trainers/rl/curiosity_probe.h"
#include "m2as/trainers/rl/round_metrics.h"
#include "trainers/two_ranks.h"

using namespace m2as::trainers;

TEST(RoundMetrics, TheHeaderIsTheRowsNamesInTheDocumentedOrder) {
  EXPECT_EQ(RoundMetrics::header(), (std::vector<std::string>{"round",
                                                              "episodes",
                                                              "transitions",
                                                              "updates",
                                                              "epsilon",
                                                              "seconds",
                                                              "seconds_worlds",
                                                              "seconds_acting",
                                                              "seconds_env",
                                                              "seconds_learning",
                                                              "seconds_evaluation",
                                                              "steps_per_second",
                                                              "train_return",
                                                              "train_observations",
                                                              "train_path_length",
                                                              "loss",
                                                              "reward_loss",
                                                              "grad_norm",
                                                              "mean_q",
                                                              "mean_abs_td",
                                                              "eval_return",
                                                              "eval_return_ci95",
                                                              "eval_accuracy",
                                                              "eval_path_length",
                                                              "eval_observations",
                                                              "eval_mia_accuracy",
                                                              "eval_mia_reward"}));
}

TEST(RoundMetrics, MeansComeFromTheTotalsOverEveryRanksWorldsAndUpdates) {
  RoundTotals t;
  t.team_return = 12, t.observations = 30, t.path_length = 48;  // over 2 ranks × 3 worlds
  t.joint_steps = 24, t.transitions = 101;
  t.loss = 8, t.mean_q = 4, t.mean_abs_td = 2, t.reward_loss = 1, t.grad_norm = 16;  // 2 updates a rank
  const auto m = RoundMetrics::of(t, 5, 6, 2, 2);
  EXPECT_EQ(m.round, 5);
  EXPECT_EQ(m.transitions, 101);
  EXPECT_DOUBLE_EQ(m.train_return, 2.0);
  EXPECT_DOUBLE_EQ(m.train_observations, 5.0);
  EXPECT_DOUBLE_EQ(m.train_path_length, 8.0);
  ASSERT_TRUE(m.learning);
  EXPECT_DOUBLE_EQ(m.learning->loss, 2.0);  // 8 over 2 updates × 2 ranks
  EXPECT_DOUBLE_EQ(m.learning->mean_q, 1.0);
  EXPECT_DOUBLE_EQ(m.learning->mean_abs_td, 0.5);
  EXPECT_DOUBLE_EQ(m.learning->reward_loss, 0.25);
  EXPECT_DOUBLE_EQ(m.learning->grad_norm, 4.0);
  EXPECT_FALSE(RoundMetrics::of(t, 5, 6, 0, 2).learning);  // no update this round
}

TEST(RoundMetrics, TheRowLeavesEmptyWhatTheRoundDidNotHave) {
  RoundMetrics m;
  m.round = 3, m.episodes = 48, m.epsilon = 0.5;
  auto cells = m.row();
  ASSERT_EQ(cells.size(), RoundMetrics::header().size());
  const auto cell = [&](const std::string& name) {
    for (const auto& [n, v] : cells)
      if (n == name) return v;
    ADD_FAILURE() << name;
    return std::optional<double>();
  };
  EXPECT_EQ(cell("round"), 3.0);
  EXPECT_EQ(cell("episodes"), 48.0);
  EXPECT_EQ(cell("epsilon"), 0.5);
  EXPECT_FALSE(cell("loss"));
  EXPECT_FALSE(cell("eval_return"));
  PolicyEvaluation ev;
  ev.team_return = {1.5, 0.5, 0.25};
  ev.accuracy.mean = 0.75;
  ev.mia_accuracy = 0.6;
  m.evaluation = RoundEvaluation::of(ev);
  m.learning = UpdateMeans{0.1, 0.2, 0.3, 0.4, 0.5};
  cells = m.row();
  EXPECT_EQ(cell("eval_return"), 1.5);
  EXPECT_EQ(cell("eval_return_ci95"), 0.25);
  EXPECT_EQ(cell("eval_accuracy"), 0.75);
  EXPECT_EQ(cell("reward_loss"), 0.2);
  EXPECT_EQ(cell("mean_abs_td"), 0.5);
  const auto fields = m.progress_fields();
  std::vector<std::string> names;
  for (const auto& [n, v] : fields) names.push_back(n);
  EXPECT_EQ(names, (std::vector<std::string>{"eps", "return", "eval_return", "eval_acc", "eval_mia", "loss"}));
}

// With the curiosity module the row gains its columns at the end; without, the header is unchanged (so a run of an
// older version resumes).
TEST(RoundMetrics, TheCuriosityColumnsComeLastAndOnlyWithTheModule) {
  const auto plain = RoundMetrics::header(), with = RoundMetrics::header(true);
  ASSERT_EQ(with.size(), plain.size() + 7);
  EXPECT_TRUE(std::equal(plain.begin(), plain.end(), with.begin()));
  EXPECT_EQ(std::vector<std::string>(with.end() - 7, with.end()),
            (std::vector<std::string>{"icm_loss", "icm_inverse_loss", "icm_forward_loss", "intrinsic_return",
                                      "probe_icm_reward", "probe_icm_reward_used", "probe_class_information"}));
  RoundMetrics m;
  m.curiosity = true;
  m.learning = UpdateMeans{0.1, 0.2, 0.3, 0.4, 0.5, 1.5, 2.5, 3.5, 4.5};
  m.probe = CuriosityProbe{0.05, 0.25, 0.6};
  const auto row = m.row();
  EXPECT_EQ(row[row.size() - 7].second, 1.5);
  EXPECT_EQ(row[row.size() - 4].second, 4.5);
  EXPECT_EQ(row[row.size() - 3].second, 0.05);
  EXPECT_EQ(row[row.size() - 2].second, 0.25);
  EXPECT_EQ(row.back().second, 0.6);
}

TEST(RoundMetrics, AReductionSumsEveryFieldIntoItselfOverTheRanks) {
  // Rank r's field i holds (i + 1) · 10^r: the sum of field i over two ranks is 11 (i + 1), and a
  // field summed into another's place would show.
  const auto totals_of = [](int rank) {
    RoundTotals t;
    double i = 1;
    t.for_each_field([&](double& v) { v = i++ * (rank == 0 ? 1.0 : 10.0); });
    return t;
  };
  int fields = 0;
  totals_of(0).for_each_field([&](double&) { ++fields; });
  EXPECT_EQ(fields, 14);  // the curiosity module's four included
  std::vector<RoundTotals> reduced(2);
  m2as::testing::two_ranks([&](ProcessGroup& g) { reduced[g.rank()] = reduce_round_totals(g, totals_of(g.rank())); });
  for (auto& r : reduced) {
    double i = 1;
    r.for_each_field([&](double& v) { EXPECT_EQ(v, 11.0 * i++); });
    EXPECT_EQ(r.team_return, 11.0);
    EXPECT_EQ(r.grad_norm, 110.0);
  }
  ProcessGroup single;  // one process: its own totals
  EXPECT_EQ(reduce_round_totals(single, totals_of(1)).transitions, 50.0);
}
