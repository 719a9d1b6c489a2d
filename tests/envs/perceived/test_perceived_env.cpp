// Tests of envs/perceived/src/perceived_env.cpp and expected_gains.cpp, the perceived environment of
// docs/design.md#perceived-environment: state construction, masks, the KL reward, NOP, termination, team reward,
// batching across worlds, kept worlds, determinism, candidate permutations and the belief gains. The class belief and
// its reward: test_class_belief.cpp; the layout: test_state_layout.cpp; the lattice rule: test_lattice.cpp.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/core/error.h"
#include "m2as/envs/perceived/perceived_env.h"

using namespace m2as;
using namespace m2as::envs;
using m2as::testing::env_vae;
using m2as::testing::slot_of;
using m2as::testing::small_env_options;

TEST(PerceivedEnv, StateHoldsTheNearestUnseenPoIsByPathDistance) {
  PerceivedEnv env(small_env_options(6), env_vae(), 1);
  env.reset(0, 11);
  const auto& b = env.batch();
  ASSERT_EQ(b.state.sizes(), (c10::IntArrayRef{3, 4 * 2 + 4}));
  const auto d = robot_object_distances(env.world(0), /*normalised=*/true);
  for (int k = 0; k < 3; ++k) {
    std::vector<std::pair<double, int>> all;
    for (int n = 0; n < 6; ++n) all.emplace_back(d(k, n), n);
    std::sort(all.begin(), all.end());
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(b.candidate_object[k][i].item<int64_t>(), all[i].second) << "robot " << k << " slot " << i;
      EXPECT_NEAR(b.state[k][8 + i].item<float>(), all[i].first, 1e-6);  // D_i
      EXPECT_NEAR(b.candidate_distance[k][i].item<float>(), all[i].first, 1e-6);
    }
    // Before any observation every embedding is the prior: μ = 0.
    EXPECT_EQ(b.state[k].slice(0, 0, 8).abs().sum().item<float>(), 0.f);
    EXPECT_EQ(b.head[k].item<int64_t>(), k);  // camera, lidar, proximity heads
  }
  EXPECT_TRUE(b.mask.all().item<bool>());
}

TEST(PerceivedEnv, CandidateNeededIsTheRobotsModalityInTheClassesIdentifyingSet) {
  PerceivedEnv env(small_env_options(6), env_vae(), 1);
  env.reset(0, 13);
  const auto& b = env.batch();
  const auto table = default_class_table();
  int needed = 0;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 4; ++i) {
      const int n = static_cast<int>(b.candidate_object[k][i].item<int64_t>());
      const unsigned set = identifying_modalities(table, env.world(0).objects[n].class_id);
      EXPECT_EQ(b.candidate_needed[k][i].item<bool>(), ((set >> k) & 1u) != 0) << "robot " << k << " slot " << i;
      needed += b.candidate_needed[k][i].item<bool>();
    }
  EXPECT_GT(needed, 0);
}

TEST(PerceivedEnv, FewerPoIsThanSlotsArePaddedAndMasked) {
  PerceivedEnv env(small_env_options(2), env_vae(), 1);
  env.reset(0, 3);
  const auto& b = env.batch();
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(b.mask[k][0].item<bool>() && b.mask[k][1].item<bool>());
    EXPECT_FALSE(b.mask[k][2].item<bool>() || b.mask[k][3].item<bool>());
    EXPECT_TRUE(b.mask[k][4].item<bool>());  // NOP
    EXPECT_EQ(b.candidate_object[k][3].item<int64_t>(), -1);
    EXPECT_EQ(b.state[k][8 + 3].item<float>(), 0.f);
  }
  // A masked action is refused, naming what is wrong.
  try {
    env.step(torch::tensor({3, 0, 0}, torch::kLong));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is masked"), std::string::npos) << e.what();
  }
}

TEST(PerceivedEnv, RewardIsTheKlOfTheEmbeddingBeforeAndAfter) {
  PerceivedEnv env(small_env_options(5), env_vae(), 1);
  env.reset(0, 5);
  const auto b = env.batch();
  const int target = static_cast<int>(b.candidate_object[0][0].item<int64_t>());
  // Camera and lidar observe the same PoI in one step (camera first), proximity another.
  const int lidar_slot = slot_of(b, 1, target);
  ASSERT_GE(lidar_slot, 0);
  auto r = env.step(torch::tensor({0, lidar_slot, 1}, torch::kLong));
  // The camera's reward: KL(prior ‖ q(z | camera)) — recompute from the lidar's view.
  const auto mu = env.mu(0), logvar = env.logvar(0);
  EXPECT_EQ(env.visits(0)[target], 0b011);
  // Reward of robot 1 (lidar) = KL(z_after_camera ‖ z_after_both); check it through a replay:
  PerceivedEnv replay(small_env_options(5), env_vae(), 1);
  replay.reset(0, 5);
  auto r_cam = replay.step(torch::tensor({0, 4, 4}, torch::kLong));  // camera only; others NOP
  torch_modules::Gaussian prior{torch::zeros({1, 2}), torch::zeros({1, 2})};
  torch_modules::Gaussian after_cam{replay.mu(0)[target].unsqueeze(0), replay.logvar(0)[target].unsqueeze(0)};
  EXPECT_NEAR(r_cam.robot_reward[0].item<float>(), torch_modules::kl_divergence(prior, after_cam).item<float>(), 1e-5);
  EXPECT_NEAR(r.robot_reward[0].item<float>(), r_cam.robot_reward[0].item<float>(), 1e-5);
  EXPECT_GT(r.robot_reward[0].item<float>(), 0.f);
  EXPECT_GE(r.robot_reward[1].item<float>(), 0.f);
  EXPECT_EQ(r_cam.robot_reward[1].item<float>(), 0.f);  // NOP gives 0
  EXPECT_EQ(r_cam.robot_reward[2].item<float>(), 0.f);
  // Team reward: the mean over the K robots.
  EXPECT_NEAR(r.team_reward[0].item<float>(), r.robot_reward.sum().item<float>() / 3, 1e-6);
  (void)mu;
  (void)logvar;
}

TEST(PerceivedEnv, TravelCostScaleAndSumAreConfiguration) {
  auto opts = small_env_options(5).travel_cost(0.5).reward_scale(2.0).team_reward(TeamReward::kSum);
  PerceivedEnv a(small_env_options(5), env_vae(), 1), b(opts, env_vae(), 1);
  a.reset(0, 8);
  b.reset(0, 8);
  const float D = b.batch().candidate_distance[0][1].item<float>();
  auto ra = a.step(torch::tensor({1, 0, 2}, torch::kLong));
  auto rb = b.step(torch::tensor({1, 0, 2}, torch::kLong));
  EXPECT_NEAR(rb.robot_reward[0].item<float>(), 2.0f * ra.robot_reward[0].item<float>() - 0.5f * D, 1e-5);
  EXPECT_NEAR(rb.team_reward[0].item<float>(), rb.robot_reward.sum().item<float>(), 1e-5);
  EXPECT_NEAR(rb.kl[0].item<float>(), ra.kl[0].item<float>(), 1e-6);
  // individual: each robot keeps its own reward; the team's is reported as the mean.
  PerceivedEnv ind(small_env_options(5).team_reward(TeamReward::kIndividual), env_vae(), 1);
  ind.reset(0, 8);
  auto ri = ind.step(torch::tensor({1, 0, 2}, torch::kLong));
  EXPECT_TRUE(torch::equal(ri.robot_reward, ra.robot_reward));
  EXPECT_NEAR(ri.team_reward[0].item<float>(), ri.robot_reward.sum().item<float>() / 3, 1e-6);
}

TEST(PerceivedEnv, AnExpectedRewardIsTheChosenCandidatesBeliefGainAndTheEpisodeIsUnchanged) {
  // expected_reward pays scale · (the belief gain of the chosen candidate, on draws of its own) −
  // λ_d · D; the observations, the fusion and the realised KL stay those of the plain env. Robots are
  // credited in turn: a candidate an earlier robot observed in the same step has the gain of the
  // belief that robot left, every other one the gain of the belief all decided on.
  auto opts = small_env_options(5).travel_cost(0.5).reward_scale(2.0).team_reward(TeamReward::kIndividual);
  PerceivedEnv plain(opts, env_vae(), 1), expected(opts.expected_reward(true), env_vae(), 1);
  int shared_total = 0;
  for (uint64_t seed : {8, 9}) {
    plain.reset(0, seed);
    expected.reset(0, seed);
    for (int t = 0; t < 3; ++t) {
      const auto& b = expected.batch();
      if (!b.active.any().item<bool>()) break;
      auto actions = torch::full({3}, expected.num_candidates(), torch::kLong);
      for (int k = 0; k < 3; ++k)
        if (b.active[k].item<bool>()) actions[k] = 0;
      // The evaluator's draws (0) and greedy's (1) differ from the reward's own.
      const auto own = expected.expected_gains(GainEstimate::kBelief, 2);
      const auto D = b.candidate_distance.clone();
      const auto mask = b.mask.clone(), active = b.active.clone(), object = b.candidate_object.clone();
      // Per robot, whether candidate i is a PoI a robot before it observes in this step.
      auto touched = [&](int k, int64_t i) {
        for (int j = 0; j < k; ++j)
          if (active[j].item<bool>() && object[j][0].item<int64_t>() == object[k][i].item<int64_t>()) return true;
        return false;
      };
      int shared = 0;
      auto rp = plain.step(actions);
      auto re = expected.step(actions);
      EXPECT_TRUE(torch::equal(rp.kl, re.kl)) << "seed " << seed << " step " << t;
      // Every action's reward (the reward head's targets): the same formula for each valid
      // candidate, 0 for NOP, nothing for idle robots; the plain env gives none.
      EXPECT_FALSE(rp.candidate_reward.defined());
      ASSERT_TRUE(re.candidate_reward.defined());
      for (int k = 0; k < 3; ++k) {
        const bool acting = active[k].item<bool>();
        EXPECT_TRUE(torch::equal(re.candidate_valid[k], acting ? mask[k] : torch::zeros_like(mask[k])));
        for (int64_t i = 0; acting && i < expected.num_candidates(); ++i) {
          if (!mask[k][i].item<bool>()) continue;
          const float before = 2.0f * own[k][i].item<float>() - 0.5f * D[k][i].item<float>();
          if (touched(k, i)) {
            EXPECT_NE(re.candidate_reward[k][i].item<float>(), before);
            ++shared;
          } else {
            EXPECT_NEAR(re.candidate_reward[k][i].item<float>(), before, 1e-5);
          }
        }
        if (acting) {
          EXPECT_EQ(re.candidate_reward[k][expected.num_candidates()].item<float>(), 0.0f);
          EXPECT_EQ(re.candidate_reward[k][actions[k].item<int64_t>()].item<float>(), re.robot_reward[k].item<float>());
        }
      }
      EXPECT_TRUE(torch::equal(plain.mu(0), expected.mu(0)));
      for (int k = 0; k < 3; ++k) {
        if (actions[k].item<int64_t>() != 0 || touched(k, 0)) continue;
        EXPECT_NEAR(re.robot_reward[k].item<float>(), 2.0f * own[k][0].item<float>() - 0.5f * D[k][0].item<float>(),
                    1e-5)
            << "seed " << seed << " step " << t << " robot " << k;
        EXPECT_NE(re.robot_reward[k].item<float>(), rp.robot_reward[k].item<float>());
      }
      shared_total += shared;
    }
  }
  EXPECT_GT(shared_total, 0) << "no step had two robots on one PoI: the in-turn credit went untested";
}

TEST(PerceivedEnv, ReverseKlDirection) {
  PerceivedEnv env(small_env_options(4).kl_direction(KlDirection::kReverse), env_vae(), 1);
  env.reset(0, 2);
  const int n = static_cast<int>(env.batch().candidate_object[2][0].item<int64_t>());
  auto r = env.step(torch::tensor({4, 4, 0}, torch::kLong));
  torch_modules::Gaussian prior{torch::zeros({1, 2}), torch::zeros({1, 2})};
  torch_modules::Gaussian after{env.mu(0)[n].unsqueeze(0), env.logvar(0)[n].unsqueeze(0)};
  EXPECT_NEAR(r.robot_reward[2].item<float>(), torch_modules::kl_divergence(after, prior).item<float>(), 1e-5);
}

TEST(PerceivedEnv, QuasiMyopicSeenPoIsDropOutForThatModalityOnly) {
  PerceivedEnv env(small_env_options(6), env_vae(), 1);
  env.reset(0, 21);
  const int target = static_cast<int>(env.batch().candidate_object[0][0].item<int64_t>());
  env.step(torch::tensor({0, 4, 4}, torch::kLong));  // camera observes; lidar, proximity stop
  const auto& b = env.batch();
  EXPECT_EQ(slot_of(b, 0, target), -1);  // the camera's horizon moved on
  EXPECT_TRUE(b.active[0].item<bool>());
  EXPECT_FALSE(b.active[1].item<bool>());  // NOP: done
  EXPECT_FALSE(b.active[2].item<bool>());
  // NOP marked every PoI visited for lidar and proximity.
  for (int n = 0; n < 6; ++n) EXPECT_EQ(env.visits(0)[n] & 0b110, 0b110);
}

TEST(PerceivedEnv, EpisodeEndsWhenNoRobotHasAPoILeftOrAtTheStepLimit) {
  PerceivedEnv env(small_env_options(2), env_vae(), 1);
  env.reset(0, 4);
  auto r1 = env.step(torch::tensor({0, 0, 0}, torch::kLong));
  EXPECT_FALSE(r1.done[0].item<bool>());
  auto r2 = env.step(torch::tensor({0, 0, 0}, torch::kLong));
  EXPECT_TRUE(r2.done[0].item<bool>());
  EXPECT_TRUE(r2.robot_done.all().item<bool>());
  EXPECT_FALSE(env.batch().active.any().item<bool>());
  EXPECT_EQ(env.stats(0).observations, 6);
  EXPECT_EQ(env.stats(0).steps, 2);
  // A finished world ignores further actions and gives 0.
  auto r3 = env.step(torch::tensor({0, 0, 0}, torch::kLong));
  EXPECT_EQ(r3.team_reward[0].item<float>(), 0.f);

  PerceivedEnv limited(small_env_options(5).max_steps(1), env_vae(), 1);
  limited.reset(0, 4);
  EXPECT_TRUE(limited.step(torch::tensor({0, 0, 0}, torch::kLong)).done[0].item<bool>());
}

TEST(PerceivedEnv, WorldsSideBySideEqualSeparateWorlds) {
  PerceivedEnv both(small_env_options(5), env_vae(), 2);
  both.reset_all({31, 32});
  PerceivedEnv one(small_env_options(5), env_vae(), 1), two(small_env_options(5), env_vae(), 1);
  one.reset(0, 31);
  two.reset(0, 32);
  EXPECT_TRUE(torch::equal(both.batch().state, torch::cat({one.batch().state, two.batch().state})));
  auto r = both.step(torch::tensor({0, 1, 2, 2, 0, 1}, torch::kLong));
  auto r1 = one.step(torch::tensor({0, 1, 2}, torch::kLong));
  auto r2 = two.step(torch::tensor({2, 0, 1}, torch::kLong));
  EXPECT_TRUE(torch::allclose(r.robot_reward, torch::cat({r1.robot_reward, r2.robot_reward}), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(both.batch().state, torch::cat({one.batch().state, two.batch().state}), 1e-5, 1e-6));
}

// Worlds built side by side on two threads are those of one thread: the same states, distances
// and rewards, bit for bit.
TEST(PerceivedEnv, ResetAllOnTwoThreadsEqualsOneThread) {
  const int before = at::get_num_threads();
  PerceivedEnv one(small_env_options(5), env_vae(), 4), two(small_env_options(5), env_vae(), 4);
  torch::set_num_threads(1);
  one.reset_all({41, 42, 43, 44});
  torch::set_num_threads(2);
  two.reset_all({41, 42, 43, 44});
  torch::set_num_threads(1);
  EXPECT_TRUE(torch::equal(one.batch().state, two.batch().state));
  EXPECT_TRUE(torch::equal(one.batch().candidate_distance, two.batch().candidate_distance));
  for (int e = 0; e < 4; ++e) EXPECT_EQ(one.world(e).fields[0].values(), two.world(e).fields[0].values()) << e;
  const auto actions = torch::zeros({12}, torch::kLong);
  EXPECT_TRUE(torch::equal(one.step(actions).robot_reward, two.step(actions).robot_reward));
  torch::set_num_threads(before);
}

TEST(PerceivedEnv, KeptWorldsPlayAsBuiltOnesAndTheRobotsStartAgain) {
  // keep_worlds copies a world kept from an earlier reset instead of building it again: the
  // episodes must equal those of an environment that builds every world, also after the kept
  // world's episode moved its robots, and a seed repeated within one reset is one world.
  PerceivedEnv built(small_env_options(5), env_vae(), 3), kept(small_env_options(5), env_vae(), 3);
  kept.keep_worlds(2);
  const auto actions = torch::zeros({9}, torch::kLong);
  for (const std::vector<uint64_t>& seeds : {std::vector<uint64_t>{51, 52, 52}, {52, 53, 51}, {51, 51, 52}}) {
    built.reset_all(seeds);
    kept.reset_all(seeds);
    for (int e = 0; e < 3; ++e) {
      ASSERT_EQ(kept.world(e).num_robots(), built.world(e).num_robots());
      for (int k = 0; k < kept.world(e).num_robots(); ++k)
        EXPECT_EQ(kept.world(e).robots[k].pose.position, built.world(e).robots[k].pose.position) << e;
      EXPECT_EQ(kept.world(e).fields[1].values(), built.world(e).fields[1].values()) << e;
    }
    for (int t = 0; t < 3; ++t) {  // moves the robots of the worlds kept
      EXPECT_TRUE(torch::equal(kept.batch().state, built.batch().state)) << "step " << t;
      EXPECT_TRUE(torch::equal(kept.step(actions).robot_reward, built.step(actions).robot_reward)) << "step " << t;
    }
  }
  EXPECT_EQ(kept.kept_worlds(), 2u);  // 51 and 52; 53 came when there was no room
  EXPECT_EQ(built.kept_worlds(), 0u);
  kept.keep_worlds(0);
  EXPECT_EQ(kept.kept_worlds(), 0u);
  kept.reset(1, 52);
  built.reset(1, 52);
  EXPECT_TRUE(torch::equal(kept.batch().state, built.batch().state));
}

TEST(PerceivedEnv, SameSeedAndActionsGiveTheSameEpisodeAndGainsDoNotDisturbIt) {
  PerceivedEnv a(small_env_options(5), env_vae(), 1), b(small_env_options(5), env_vae(), 1);
  a.reset(0, 77);
  b.reset(0, 77);
  auto gains = b.expected_gains();  // must not touch b's random streams
  EXPECT_EQ(gains.sizes(), (c10::IntArrayRef{3, 4}));
  EXPECT_TRUE((gains >= 0).all().item<bool>());
  for (int t = 0; t < 3; ++t) {
    auto ra = a.step(torch::tensor({0, 0, 0}, torch::kLong));
    auto rb = b.step(torch::tensor({0, 0, 0}, torch::kLong));
    EXPECT_TRUE(torch::equal(ra.robot_reward, rb.robot_reward)) << "step " << t;
    if (ra.done[0].item<bool>()) break;
  }
  EXPECT_TRUE(torch::equal(a.mu(0), b.mu(0)));
}

namespace {
/// A PoI robot `a` and robot `b` both have as candidates, and its slot in `a`'s state: (object, slot), (−1, −1) for
/// none.
std::pair<int, int> shared_candidate(const RobotBatch& batch, int a, int b) {
  for (int i = 0; i < batch.candidate_object.size(1); ++i) {
    const int o = static_cast<int>(batch.candidate_object[a][i].item<int64_t>());
    if (o >= 0 && slot_of(batch, b, o) >= 0) return {o, i};
  }
  return {-1, -1};
}
}  // namespace

TEST(PerceivedEnv, OptionalSigmaAndVisitBitsExtendTheState) {
  PerceivedEnv env(small_env_options(5).include_sigma(true).include_visits(true), env_vae(), 1);
  env.reset(0, 9);
  EXPECT_EQ(env.state_dim(), 4 * 2 + 4 + 4 * 2 + 4 * 3);
  const auto& s = env.batch().state;
  EXPECT_FLOAT_EQ(s[0][12].item<float>(), 1.f);  // σ of the prior
  EXPECT_FLOAT_EQ(s[0][20].item<float>(), 0.f);  // no visit bits yet
  // An object that both the camera and the lidar have as candidates; the lidar observes it.
  const auto [n, lidar_slot] = shared_candidate(env.batch(), 1, 0);
  ASSERT_GE(n, 0);
  // The camera observes another object (with 5 objects its 4 remaining ones stay candidates).
  const int camera_slot = slot_of(env.batch(), 0, n) == 0 ? 1 : 0;
  env.step(torch::tensor({camera_slot, lidar_slot, 4}, torch::kLong));
  const auto& b = env.batch();
  const int slot = slot_of(b, 0, n);  // the camera still has n as a candidate
  ASSERT_GE(slot, 0);
  EXPECT_FLOAT_EQ(b.state[0][20 + slot * 3 + 1].item<float>(), 1.f);  // lidar bit
  EXPECT_FLOAT_EQ(b.state[0][20 + slot * 3 + 0].item<float>(), 0.f);
}

TEST(PerceivedEnv, StateFeaturesPutTheFrozenIcmsPhiOfEachReadingInPlaceOfMu) {
  // docs/design.md#icm-state: the mean block holds M · F features per slot, modality m's φ of its reading at m · F.
  const int F = 4;
  PerceivedEnv probe(small_env_options(5), env_vae(), 1);
  const auto X = probe.reading_width();
  torch::manual_seed(3);
  torch_modules::ICM icm(torch_modules::ICMOptions(X, 5, 3).feature_dim(F).encoder_hidden({8}));
  PerceivedEnv env(small_env_options(5).include_visits(true).state_features(F), env_vae(), 1);
  try {
    env.reset(0, 9);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("set_state_features"), std::string::npos) << e.what();
  }
  env.set_state_features(icm);
  env.reset(0, 9);
  EXPECT_EQ(env.state_dim(), 4 * 3 * F + 4 + 4 * 3);
  EXPECT_EQ(env.batch().state.slice(1, 0, 4 * 3 * F).abs().sum().item<float>(), 0.f);  // nothing observed yet
  // The lidar (head 1) observes a PoI the camera also has as a candidate.
  const auto [n, lidar_slot] = shared_candidate(env.batch(), 1, 0);
  ASSERT_GE(n, 0);
  // The camera observes another PoI (a NOP would end its episode); with 5 PoIs n stays its candidate.
  const int camera_slot = slot_of(env.batch(), 0, n) == 0 ? 1 : 0;
  const auto r = env.step(torch::tensor({camera_slot, lidar_slot, 4}, torch::kLong));
  torch::NoGradGuard no_grad;
  const auto phi = icm->features(r.readings.slice(0, 1, 2), torch::tensor({1}, torch::kLong))[0];
  const int slot = slot_of(env.batch(), 0, n);  // still the camera's candidate (it has not seen it)
  ASSERT_GE(slot, 0);
  const auto mean = env.batch().state[0].slice(0, slot * 3 * F, (slot + 1) * 3 * F);
  EXPECT_TRUE(torch::allclose(mean.slice(0, F, 2 * F), phi, 1e-6, 1e-6)) << mean << phi;
  EXPECT_EQ(mean.slice(0, 0, F).abs().sum().item<float>(), 0.f);  // the camera's and proximity's places stay 0
  EXPECT_EQ(mean.slice(0, 2 * F, 3 * F).abs().sum().item<float>(), 0.f);
  EXPECT_GT(phi.abs().sum().item<float>(), 0.f);
  EXPECT_GT(env.mu(0)[n].abs().sum().item<float>(), 0.f);  // μ is fused as before, for the belief and the reward
  // The ICM must fit: its feature size, its input (raw readings), and σ has no place beside φ.
  PerceivedEnv other(small_env_options(5).state_features(F + 1), env_vae(), 1);
  EXPECT_THROW(other.set_state_features(icm), Error);
  torch_modules::ICM on_state(torch_modules::ICMOptions(X + 1, 5, 3).feature_dim(F));
  EXPECT_THROW(env.set_state_features(on_state), Error);
  EXPECT_THROW(PerceivedEnv(small_env_options(5).include_sigma(true).state_features(F), env_vae(), 1), Error);
  PerceivedEnv plain(small_env_options(5), env_vae(), 1);
  EXPECT_THROW(plain.set_state_features(icm), Error);
}

TEST(PerceivedEnv, PermutingCandidatesMovesEveryBlockOfASlotTogether) {
  PerceivedEnv env(small_env_options(5).include_sigma(true).include_visits(true), env_vae(), 1);
  // I = 4, D = 2, M = 3: S = 8 + 4 + 8 + 12 = 32; column c holds c.
  auto state = torch::arange(32, torch::kFloat).unsqueeze(0).repeat({2, 1});
  auto perm = torch::tensor({{3, 2, 1, 0}, {1, 0, 2, 3}}, torch::kLong);
  auto p = env.permute_candidates(state, perm);
  // Row 0, new slot 0 = old slot 3: μ (6, 7), D 11, σ (18, 19), visits (29, 30, 31).
  EXPECT_TRUE(torch::equal(p[0].slice(0, 0, 2), torch::tensor({6.f, 7.f})));
  EXPECT_EQ(p[0][8].item<float>(), 11.f);
  EXPECT_TRUE(torch::equal(p[0].slice(0, 12, 14), torch::tensor({18.f, 19.f})));
  EXPECT_TRUE(torch::equal(p[0].slice(0, 20, 23), torch::tensor({29.f, 30.f, 31.f})));
  // Row 1 swaps slots 0 and 1 and leaves 2, 3.
  EXPECT_EQ(p[1][0].item<float>(), 2.f);
  EXPECT_EQ(p[1][9].item<float>(), 8.f);
  EXPECT_TRUE(torch::equal(p[1].slice(0, 4, 8), state[1].slice(0, 4, 8)));
  EXPECT_TRUE(torch::equal(p[1].slice(0, 10, 12), state[1].slice(0, 10, 12)));
  // The inverse permutation restores the state.
  EXPECT_TRUE(torch::equal(env.permute_candidates(p, perm.argsort(/*dim=*/int64_t{1}, false)), state));
  EXPECT_THROW(env.permute_candidates(state, perm.slice(1, 0, 3)), Error);
}

TEST(PerceivedEnv, VaeWhoseModalitiesDifferFromTheWorldsIsRefused) {
  torch::manual_seed(0);
  torch_modules::M2VAE wrong(
      torch_modules::M2VAEOptions({{"camera", 90}, {"lidar", 64}, {"proximity", 64}}).trunk_hidden({8}));
  try {
    PerceivedEnv env(small_env_options(), wrong, 1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'camera' input has size 90"), std::string::npos) << e.what();
  }
  torch_modules::M2VAE other(torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({8}));
  EXPECT_THROW(PerceivedEnv(small_env_options(), other, 1), Error);
}

TEST(BeliefGains, EqualBeliefsGiveEqualGainsAndStreamsAreUntouched) {
  const auto opts = small_env_options(4).oracle_samples(4);
  PerceivedEnv a(opts, env_vae(), 2), b(opts, env_vae(), 2);
  a.reset_all({5, 6});
  b.reset_all({5, 6});
  auto g = a.expected_gains(GainEstimate::kBelief);
  // At the start every PoI holds the prior: each robot's candidates tie (up to the float
  // rounding of rows at different places of one batched GEMM).
  for (int r = 0; r < 6; ++r) {
    auto row = g[r];
    auto valid = row.ge(0);
    EXPECT_TRUE(
        torch::allclose(row.index({valid}), row.index({valid})[0].expand({valid.sum().item<int64_t>()}), 1e-5, 1e-7))
        << "row " << r << ": " << row;
  }
  EXPECT_TRUE(torch::equal(g, a.expected_gains(GainEstimate::kBelief)));  // deterministic
  // Other draws: another estimate of the same gains, deterministic too.
  auto g1 = a.expected_gains(GainEstimate::kBelief, 1);
  EXPECT_FALSE(torch::equal(g, g1));
  EXPECT_TRUE(torch::equal(g1, a.expected_gains(GainEstimate::kBelief, 1)));
  EXPECT_TRUE(torch::equal(g.ge(0), g1.ge(0)));
  a.expected_gains(GainEstimate::kPrivileged);
  auto actions = torch::zeros({6}, torch::kLong);
  auto ra = a.step(actions), rb = b.step(actions);
  EXPECT_TRUE(torch::equal(ra.robot_reward, rb.robot_reward));
}

// decide_in_turn (docs/design.md#in-turn): the claims block of robot k's state holds, per candidate, the modality bits
// of the robots before it in the same world that chose that PoI; robot 0 sees none, other worlds do not count.
TEST(PerceivedEnv, InTurnClaimsShowWhatTheTeammatesBeforeChose) {
  PerceivedEnv env(small_env_options(5).decide_in_turn(true), env_vae(), 2);
  env.reset_all({9, 10});
  // I = 4, D_z = 2, M = 3: μ 0..7, D 8..11, claims 12..23 (slot i's bits at 12 + 3i).
  ASSERT_EQ(env.state_dim(), 24);
  const auto& b = env.batch();
  EXPECT_EQ(b.state.narrow(1, 12, 12).abs().sum().item<float>(), 0.f);  // the batch holds no claims
  auto joint = torch::full({6}, 4, torch::kLong);
  joint[0] = 1, joint[1] = 2, joint[3] = 0;  // world 0: camera slot 1, lidar slot 2; world 1: camera slot 0
  const auto claimed = env.claimed_states(torch::arange(6, torch::kLong), joint);
  auto expected = b.state.clone();
  auto claim = [&](int row, int64_t object, int teammate) {
    const int slot = slot_of(b, row, static_cast<int>(object));
    if (slot >= 0) expected[row][12 + 3 * slot + env.head_of(teammate)] = 1.f;
  };
  const int64_t cam0 = b.candidate_object[0][1].item<int64_t>(), lidar0 = b.candidate_object[1][2].item<int64_t>();
  const int64_t cam1 = b.candidate_object[3][0].item<int64_t>();
  claim(1, cam0, 0);                       // world 0's lidar sees the camera's choice
  claim(2, cam0, 0), claim(2, lidar0, 1);  // its proximity robot sees both
  claim(4, cam1, 0), claim(5, cam1, 0);    // world 1's robots see only world 1's camera
  EXPECT_TRUE(torch::equal(claimed, expected));
  EXPECT_GT(claimed.narrow(1, 12, 12).sum().item<float>(), 1.f);  // some claim is in view: the test can fail
  EXPECT_TRUE(torch::equal(claimed[0], b.state[0]));              // robot 0 decides first
  // Rows in any order and subset; without the option the states are the batch's.
  EXPECT_TRUE(torch::equal(env.claimed_states(torch::tensor({5, 2}, torch::kLong), joint),
                           expected.index_select(0, torch::tensor({5, 2}, torch::kLong))));
  PerceivedEnv plain(small_env_options(5), env_vae(), 2);
  plain.reset_all({9, 10});
  EXPECT_TRUE(torch::equal(plain.claimed_states(torch::arange(6, torch::kLong), joint), plain.batch().state));
  EXPECT_THROW(env.claimed_states(torch::arange(6, torch::kLong), torch::zeros({5}, torch::kLong)), Error);
}
