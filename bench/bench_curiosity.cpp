// The curiosity module's cost beside the DQN update it rides on (docs/design.md#curiosity, #benchmarks): the
// recommended team's sizes (policy state S = 56: I = 8 slots of μ ∈ R², D, H and 3 claim bits; A = 9; M = 3), 3-step
// windows, batch 64, one thread. BM_ICMUpdate: one ICM update (curiosity.updates_per_update 1) on 64 rows drawn from
// a replay of 20 000, Arg: the observation (0: the policy state, X = 56; 1: raw readings, X = 96). BM_IntrinsicReturn:
// the normalised 3-step return the DQN's batch gains. Items = replay rows. Compare BM_EquivariantUpdate/vdn:0 (the
// DQN update of the same team).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "m2as/agents/curiosity.h"
#include "m2as/agents/replay.h"

namespace {

using namespace m2as;
using namespace m2as::agents;

constexpr int64_t kS = 56, kA = 9, kM = 3, kN = 3, kRows = 20000, kBatch = 64;

ReplayBuffer filled(int64_t X) {
  ReplayBuffer replay(ReplayOptions(kRows, kS, kA).n_step(kN).curiosity_dim(X));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  auto mask = at::rand({kRows, kA}, gen) < 0.7;
  mask.select(1, kA - 1).fill_(true);
  Transitions t{at::randn({kRows, kS}, gen),
                torch::arange(kRows, torch::kLong).remainder(kM),
                torch::full({kRows}, kA - 1, torch::kLong),
                at::randn({kRows}, gen),
                at::randn({kRows, kS}, gen),
                mask,
                (at::rand({kRows}, gen) < 0.1).to(torch::kFloat),
                torch::full({kRows}, 0.95f * 0.95f * 0.95f)};
  t.curiosity_obs = at::randn({kRows, kN + 1, X}, gen);
  t.curiosity_action = torch::full({kRows, kN}, kA - 1, torch::kLong);  // NOP is valid in every window step
  t.curiosity_mask = mask.unsqueeze(1).expand({kRows, kN, kA}).clone();
  replay.add(t);
  return replay;
}

CuriosityOptions options(int64_t X) {
  return CuriosityOptions(torch_modules::ICMOptions(X, kA, kM)).batch_size(kBatch).seed(1);
}

void BM_ICMUpdate(benchmark::State& state) {
  const int64_t X = state.range(0) == 0 ? kS : 96;
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(1);
  auto replay = filled(X);
  Curiosity curiosity(options(X));
  for (int k = 0; k < 5; ++k) curiosity.train_step(replay);
  for (auto _ : state) benchmark::DoNotOptimize(curiosity.train_step(replay).loss);
  state.SetItemsProcessed(state.iterations() * kBatch);
  state.counters["threads"] = at::get_num_threads();
  state.counters["updates/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  torch::set_num_threads(threads_before);
}

void BM_IntrinsicReturn(benchmark::State& state) {
  const int64_t X = state.range(0) == 0 ? kS : 96;
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(1);
  auto replay = filled(X);
  Curiosity curiosity(options(X));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(4);
  const auto batch = replay.sample(kBatch, gen).batch;
  for (auto _ : state) benchmark::DoNotOptimize(curiosity.intrinsic_returns(batch, 0.95).data_ptr());
  state.SetItemsProcessed(state.iterations() * kBatch);
  state.counters["threads"] = at::get_num_threads();
  torch::set_num_threads(threads_before);
}

}  // namespace

BENCHMARK(BM_ICMUpdate)->ArgNames({"readings"})->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_IntrinsicReturn)->ArgNames({"readings"})->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();
