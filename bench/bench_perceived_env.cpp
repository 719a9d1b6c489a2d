// Perceived-environment step of docs/design.md#benchmarks: the default world (docs/design.md#world: 8 m × 8 m
// procedural map, N = 8 PoIs, K = 3 robots, sensors 96 / 64 / 64) on an M²VAE of the docs/design.md#m2vae sizes (trunks
// 256 → 128, subset heads 64, decoders 128 → 256, D_z = 2; random weights: the cost does not
// depend on them). One joint action: every robot drives to its nearest open PoI (ray casting
// of its reading), in-place fusion of the three observations (one fuse per robot index, batched
// over the E worlds), the KL rewards, the new candidates and policy states. E = 1 and E = 16
// worlds side by side; items = joint actions × worlds. A world whose robots have nothing left
// to observe is reset outside the timed region, so every timed step observes with all K robots.
// Reset (make_world of each world and the prior embeddings) is measured apart, on 1 and 2 threads;
// items = worlds.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "m2as/envs/perceived/perceived_env.h"

using namespace m2as;
using namespace m2as::envs;

namespace {

torch_modules::M2VAE spec_vae() {
  torch::manual_seed(0);
  return torch_modules::M2VAE(torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 64}, {"proximity", 64}}));
}

std::vector<uint64_t> seeds_for(int E, uint64_t& next) {
  std::vector<uint64_t> seeds(E);
  for (auto& s : seeds) s = next++;
  return seeds;
}

// Candidate 1 (action 0) for every robot that has one, NOP otherwise; true when every robot
// of every world still has a PoI to observe.
bool nearest_actions(const PerceivedEnv& env, torch::Tensor& actions) {
  const auto can = env.batch().mask.select(1, 0) & env.batch().active;
  actions = torch::where(can, torch::zeros_like(actions), torch::full_like(actions, env.num_candidates()));
  return can.view({env.num_envs(), env.num_robots()}).all(1).all().item<bool>();
}

}  // namespace

static void BM_PerceivedEnvJointStep(benchmark::State& state) {
  torch::set_num_threads(1);
  const int E = static_cast<int>(state.range(0));
  PerceivedEnv env(PerceivedEnvOptions(), spec_vae(), E);
  uint64_t next_seed = 1;
  env.reset_all(seeds_for(E, next_seed));
  auto actions = torch::zeros({E * env.num_robots()}, torch::kLong);
  int64_t observations = 0;
  for (auto _ : state) {
    if (!nearest_actions(env, actions)) {
      state.PauseTiming();
      env.reset_all(seeds_for(E, next_seed));
      nearest_actions(env, actions);
      state.ResumeTiming();
    }
    auto r = env.step(actions);
    benchmark::DoNotOptimize(r.team_reward.data_ptr());
    observations += E * env.num_robots();
  }
  state.SetItemsProcessed(state.iterations() * E);
  state.counters["worlds"] = E;
  state.counters["observations/s"] = benchmark::Counter(static_cast<double>(observations), benchmark::Counter::kIsRate);
  state.counters["threads"] = at::get_num_threads();
}
BENCHMARK(BM_PerceivedEnvJointStep)->Arg(1)->Arg(16)->Unit(benchmark::kMillisecond);

static void BM_PerceivedEnvResetAll(benchmark::State& state) {
  torch::set_num_threads(static_cast<int>(state.range(1)));  // worlds are built on these threads
  const int E = static_cast<int>(state.range(0));
  PerceivedEnv env(PerceivedEnvOptions(), spec_vae(), E);
  uint64_t next_seed = 1;
  for (auto _ : state) {
    env.reset_all(seeds_for(E, next_seed));
    benchmark::DoNotOptimize(env.batch().state.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * E);
  state.counters["worlds"] = E;
  state.counters["threads"] = at::get_num_threads();
  torch::set_num_threads(1);
}
BENCHMARK(BM_PerceivedEnvResetAll)
    ->ArgNames({"worlds", "threads"})
    ->Args({1, 1})
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The evaluator's estimates of every candidate's gain (docs/design.md#evaluation) at E = 20 (the
// evaluation's worlds), right after a reset: arg 0 = privileged (S simulated observations per
// candidate, ray casting and fusion), 1 = belief (S decoded draws from the belief, fusion). Items =
// robot decisions whose I gains are estimated.
static void BM_ExpectedGains(benchmark::State& state) {
  torch::set_num_threads(1);
  const int E = 20;
  const auto estimate = state.range(0) == 0 ? GainEstimate::kPrivileged : GainEstimate::kBelief;
  PerceivedEnv env(PerceivedEnvOptions(), spec_vae(), E);
  uint64_t next_seed = 1;
  env.reset_all(seeds_for(E, next_seed));
  for (auto _ : state) {
    auto g = env.expected_gains(estimate);
    benchmark::DoNotOptimize(g.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * E * env.num_robots());
  state.SetLabel(state.range(0) == 0 ? "privileged" : "belief");
  state.counters["threads"] = at::get_num_threads();
}
BENCHMARK(BM_ExpectedGains)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
