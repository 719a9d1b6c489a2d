// DQN update of docs/design.md#benchmarks: state 3·I = 12, trunk 12 → 128 → 128, M = 3 heads 128 → 64 → I + 1 = 5,
// ReLU; Double-DQN targets with next-state masks, Huber (δ = 1), Adam lr 1e-3, γ 0.95, gradient
// clipping at norm 10, hard target copy every 1000 updates; uniform replay of 100 000 random
// transitions; batch 64 and 256. Items = transitions, so items/s = transitions per second.
// bench/python/dqn_update.py is the same program in PyTorch.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/joint_transitions.h"
#include "m2as/agents/replay.h"

namespace {

using namespace m2as;
using namespace m2as::agents;

constexpr int64_t kState = 12, kActions = 5, kHeads = 3, kReplay = 100000;

void fill(ReplayBuffer& replay, uint64_t seed) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  for (int64_t done = 0; done < kReplay; done += 10000) {
    const int64_t n = 10000;
    auto mask = at::rand({n, kActions}, gen) < 0.7;
    mask.select(1, kActions - 1).fill_(true);  // NOP
    replay.add({at::randn({n, kState}, gen), at::randint(kHeads, {n}, gen, torch::kLong),
                at::randint(kActions, {n}, gen, torch::kLong), at::randn({n}, gen), at::randn({n, kState}, gen), mask,
                (at::rand({n}, gen) < 0.1).to(torch::kFloat), torch::full({n}, 0.95)});
  }
}

// Args: batch, threads, dispatch (0 = select, 1 = gather; the fused update, the default, groups
// its rows by head itself, so both measure the same program unless fused_update is off).
void BM_DQNUpdate(benchmark::State& state) {
  const int64_t batch = state.range(0);
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(static_cast<int>(state.range(1)));
  const auto dispatch =
      state.range(2) == 0 ? torch_modules::HeadDispatch::kSelect : torch_modules::HeadDispatch::kGather;
  DQNAgent agent(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(kState, kActions, kHeads).dispatch(dispatch))
                     .gamma(0.95)
                     .lr(1e-3)
                     .batch_size(batch)
                     .double_dqn(true)
                     .huber_delta(1.0)
                     .grad_clip_norm(10.0)
                     .target_update_every(1000)
                     .seed(0));
  ReplayBuffer replay(ReplayOptions(kReplay, kState, kActions));
  fill(replay, 1);
  for (int k = 0; k < 20; ++k) agent.train_step(replay);  // warm-up: Adam state, allocator
  for (auto _ : state) {
    auto result = agent.train_step(replay);
    benchmark::DoNotOptimize(result.loss);
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["threads"] = at::get_num_threads();
  state.counters["updates/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  torch::set_num_threads(threads_before);
}

// The network part of a fused update alone (args: batch): the three forward passes (target and
// online on s', online on s with its tape) and the written-out backward, rows grouped by head.
// Against BM_DQNUpdate it shows what the rest (targets, loss, clipping, Adam, sampling) costs.
void BM_DQNForwardBackward(benchmark::State& state) {
  const int64_t batch = state.range(0);
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(1);
  torch_modules::MultiHeadDQN online(torch_modules::MultiHeadDQNOptions(kState, kActions, kHeads)),
      target(torch_modules::MultiHeadDQNOptions(kState, kActions, kHeads));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(2);
  auto s = at::randn({batch, kState}, gen), next = at::randn({batch, kState}, gen);
  auto grad_q = at::randn({batch, kActions}, gen);
  const std::vector<int64_t> counts{batch / 3, batch / 3, batch - 2 * (batch / 3)};
  torch_modules::MultiHeadDQNTape tape;
  for (auto _ : state) {
    auto a = target->forward_sorted(next, counts);
    auto b = online->forward_sorted(next, counts);
    auto q = online->forward_sorted(s, counts, &tape);
    online->backward_sorted(tape, grad_q);
    benchmark::DoNotOptimize(q.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  torch::set_num_threads(threads_before);
}

// Acting with the equivariant network at I = 8 candidates (docs/design.md#set-layer): per slot (μ ∈ R², D, H), and with
// the set layer the 8 × 8 legs as well; trunk 128 → 128, heads 64; 24 rows (8 worlds × 3 robots), one thread,
// inference (NoGradGuard). Items = decisions. Arg: the set layer (0 / 1).
void BM_EquivariantAct(benchmark::State& state) {
  const bool pairwise = state.range(0) == 1;
  const int64_t I = 8, rows = 24;
  std::vector<int64_t> blocks{2, 1, 1};
  if (pairwise) blocks.push_back(I);
  int64_t S = 0;
  for (int64_t w : blocks) S += w * I;
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(1);
  torch::manual_seed(0);
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(S, I + 1, kHeads)
                                      .architecture(torch_modules::DQNArchitecture::kEquivariant)
                                      .candidate_blocks(blocks)
                                      .pairwise(pairwise));
  const auto s = torch::rand({rows, S});
  const auto head = torch::arange(rows, torch::kLong).remainder(kHeads);
  torch::NoGradGuard no_grad;
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(s, head));
  state.SetItemsProcessed(state.iterations() * rows);
  state.counters["threads"] = at::get_num_threads();
  torch::set_num_threads(threads_before);
}

// The recommended team's update (configs/team.yaml: equivariant network, I = 8, per slot μ ∈ R², D, H and the M = 3
// claim bits; trunk 128 → 128, heads 64; autograd and torch::optim::Adam), per robot (Arg 0) and with VDN (Arg 1,
// docs/design.md#vdn): a batch of 64 rows, which VDN's are team rows of K = 3 robots each. One thread. Items = robot
// transitions (VDN: 3 per row), so items/s compare the cost per transition learnt from.
void BM_EquivariantUpdate(benchmark::State& state) {
  const bool vdn = state.range(0) == 1;
  const int64_t I = 8, A = I + 1, K = 3, batch = 64, n = 20000;
  const std::vector<int64_t> blocks{2, 1, 1, 3};
  int64_t S = 0;
  for (int64_t w : blocks) S += w * I;
  const int threads_before = at::get_num_threads();
  torch::set_num_threads(1);
  DQNAgent agent(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(S, A, kHeads)
                                     .architecture(torch_modules::DQNArchitecture::kEquivariant)
                                     .candidate_blocks(blocks))
                     .batch_size(batch)
                     .vdn_robots(vdn ? K : 0)
                     .seed(0));
  const int64_t width = vdn ? K : 1;
  ReplayBuffer replay(ReplayOptions(n, width * S, width * A));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  const int64_t rows = n * width;
  auto mask = at::rand({rows, A}, gen) < 0.7;
  mask.select(1, A - 1).fill_(true);
  auto head = torch::arange(rows, torch::kLong).remainder(K), action = at::randint(A, {rows}, gen, torch::kLong);
  Transitions t{at::randn({rows, S}, gen),
                head,
                action,
                at::randn({rows}, gen),
                at::randn({rows, S}, gen),
                mask,
                (at::rand({rows}, gen) < 0.1).to(torch::kFloat),
                torch::full({rows}, 0.95f)};
  if (vdn) {  // every K consecutive rows one world's robots
    const auto world_done = t.done.to(torch::kBool);
    t.discount = torch::Tensor();
    t = join_team(t, torch::arange(rows, torch::kLong), K, kHeads, world_done);
  }
  replay.add(t);
  for (int k = 0; k < 5; ++k) agent.train_step(replay);
  for (auto _ : state) benchmark::DoNotOptimize(agent.train_step(replay).loss);
  state.SetItemsProcessed(state.iterations() * batch * width);
  state.counters["threads"] = at::get_num_threads();
  state.counters["updates/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  torch::set_num_threads(threads_before);
}

}  // namespace

BENCHMARK(BM_EquivariantUpdate)->ArgNames({"vdn"})->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

BENCHMARK(BM_EquivariantAct)->ArgNames({"set_layer"})->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

BENCHMARK(BM_DQNForwardBackward)->ArgNames({"batch"})->Arg(64)->Arg(256)->Unit(benchmark::kMicrosecond)->UseRealTime();

BENCHMARK(BM_DQNUpdate)
    ->ArgNames({"batch", "threads", "gather"})
    ->Args({64, 1, 0})
    ->Args({256, 1, 0})
    ->Args({64, 1, 1})
    ->Args({256, 1, 1})
    ->Args({64, 2, 0})
    ->Args({256, 2, 0})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
