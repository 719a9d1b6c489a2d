// The 2D environment of docs/design.md#world in the default configuration (8 m × 8 m procedural map, N = 8
// objects, K = 3 robots, sensors 96 / 64 / 64): one observation per modality (items =
// observations), the distance fields of a fresh world (items = fields, one Dijkstra sweep per
// object) and the whole make_world (items = worlds), the K × N robot–object distance matrix
// from the fields (items = distances), and generating the env data set (items = samples, three
// readings each). Single-threaded code; `threads` is LibTorch's setting (only the data set's
// final shuffle uses LibTorch).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "m2as/envs/perceived/env_data.h"
#include "m2as/envs/world/world.h"

using namespace m2as::envs;

static void BM_Observe(benchmark::State& state) {
  const auto modality = static_cast<Modality>(state.range(0));
  const World w = make_world(WorldOptions(), 1);
  Rng rng(2);
  int n = 0;
  for (auto _ : state) {
    auto obs = observe(w, modality, n, rng);
    benchmark::DoNotOptimize(obs.reading.data());
    n = (n + 1) % w.num_objects();
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(modality_name(modality));
}
BENCHMARK(BM_Observe)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// The N distance fields of a world (from its nav grid and viewpoints), as make_world computes
// them for every fresh episode. Items = fields; cells/s = cells reached (settled by the
// Dijkstra sweep) per second, over all fields.
static void BM_DistanceFieldsOfAFreshWorld(benchmark::State& state) {
  const World w = make_world(WorldOptions(), 3);
  int64_t reached = 0;  // cells with a finite distance, summed over the world's fields
  for (const DistanceField& f : compute_distance_fields(w.nav, w.viewpoints))
    for (int y = 0; y < w.nav.height; ++y)
      for (int x = 0; x < w.nav.width; ++x) reached += f.reachable({x, y});
  for (auto _ : state) {
    auto fields = compute_distance_fields(w.nav, w.viewpoints);
    benchmark::DoNotOptimize(fields.data());
  }
  state.SetItemsProcessed(state.iterations() * w.num_objects());
  state.counters["cells/field"] = static_cast<double>(reached) / w.num_objects();
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(reached * state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DistanceFieldsOfAFreshWorld)->Unit(benchmark::kMillisecond);

// A whole fresh world: map, placement (with reachability checks), viewpoints and fields.
static void BM_MakeWorld(benchmark::State& state) {
  uint64_t seed = 1;
  for (auto _ : state) {
    auto w = make_world(WorldOptions(), seed++);
    benchmark::DoNotOptimize(w.fields.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MakeWorld)->Unit(benchmark::kMillisecond);

// All K × N robot–object path distances of an episode, looked up in the fields.
static void BM_RobotObjectDistances(benchmark::State& state) {
  const World w = make_world(WorldOptions(), 3);
  for (auto _ : state) {
    auto d = robot_object_distances(w);
    benchmark::DoNotOptimize(d.data());
  }
  state.SetItemsProcessed(state.iterations() * w.num_robots() * w.num_objects());
}
BENCHMARK(BM_RobotObjectDistances)->Unit(benchmark::kMicrosecond);

// 1 000 samples of the env data set from 2 worlds (500 samples per world; configs/env.yaml
// draws 600 per world), world building included.
static void BM_EnvDataset(benchmark::State& state) {
  const int64_t samples = state.range(0);
  for (auto _ : state) {
    auto ds = make_env_dataset(WorldOptions(), EnvDataOptions().samples(samples).worlds(2));
    benchmark::DoNotOptimize(ds.first.labels.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * samples);
  state.counters["threads"] = at::get_num_threads();
}
BENCHMARK(BM_EnvDataset)->Arg(1000)->Unit(benchmark::kMillisecond);
