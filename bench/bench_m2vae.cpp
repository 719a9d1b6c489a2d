// M²VAE train step of docs/design.md#benchmarks: M = 3 (camera 96, lidar 64, proximity 64), shared trunks
// 256 → 128, 7 subset heads 64, decoders 128 → 256, D_z = 2, derived weighting, α = β_norm =
// 0.01, MSE, Adam 1e-3; batch 128 and 1024 on 1 thread, 1024 on 2. Items = samples.
// bench/python/m2vae_step.py is the same program in PyTorch.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "m2as/torch_modules/m2vae.h"

static void BM_M2VAETrainStep(benchmark::State& state) {
  const int64_t batch = state.range(0);
  torch::set_num_threads(static_cast<int>(state.range(1)));
  torch::manual_seed(0);
  m2as::torch_modules::M2VAE vae(m2as::torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 64}, {"proximity", 64}})
                                     .alpha(0.01)
                                     .beta_norm(0.01));
  torch::optim::Adam opt(vae->parameters(), torch::optim::AdamOptions(1e-3));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  std::vector<torch::Tensor> x{at::rand({batch, 96}, gen), at::rand({batch, 64}, gen), at::rand({batch, 64}, gen)};
  for (auto _ : state) {
    auto loss = vae->loss(x, gen);
    opt.zero_grad();
    loss.total.backward();
    opt.step();
    benchmark::DoNotOptimize(loss.total.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["threads"] = at::get_num_threads();
  torch::set_num_threads(1);
}
BENCHMARK(BM_M2VAETrainStep)
    ->ArgNames({"batch", "threads"})
    ->Args({128, 1})
    ->Args({1024, 1})
    ->Args({1024, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
