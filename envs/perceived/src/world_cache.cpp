// The world cache of docs/design.md#perceived-environment (see world_cache.h).
#include "m2as/envs/perceived/world_cache.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <exception>
#include <thread>
#include <utility>

namespace m2as::envs {

WorldCache::WorldCache(WorldOptions options, std::optional<GridMap> map)
    : options_(std::move(options)), map_(std::move(map)) {}

World WorldCache::build(uint64_t seed) const {
  return map_ ? make_world(*map_, options_, seed) : make_world(options_, seed);
}

void WorldCache::keep(size_t capacity) {
  capacity_ = capacity;
  if (capacity == 0) kept_.clear();
}

std::vector<World> WorldCache::worlds_for(const std::vector<uint64_t>& seeds) {
  const int E = static_cast<int>(seeds.size());
  std::vector<World> worlds(E);
  std::vector<int> first(E, -1);  // per world: the earlier world of the same seed, if any
  std::vector<int> build_list;    // worlds to build: first of their seed and not kept
  for (int e = 0; e < E; ++e) {
    for (int f = 0; f < e && first[e] < 0; ++f)
      if (seeds[f] == seeds[e]) first[e] = f;
    if (first[e] >= 0) continue;
    const auto kept = kept_.find(seeds[e]);
    if (kept != kept_.end())
      worlds[e] = kept->second;
    else
      build_list.push_back(e);
  }
  // A world depends on its seed only, so building them on several threads changes nothing.
  // (std::thread, not at::parallel_for: that one is serial in code compiled without -fopenmp.)
  const int B = static_cast<int>(build_list.size());
  std::vector<std::exception_ptr> failed(B);
  const int T = std::max(1, std::min(B, at::get_num_threads()));
  const auto build_share = [&](int t) {
    for (int b = t; b < B; b += T) try {
        worlds[build_list[b]] = build(seeds[build_list[b]]);
      } catch (...) {
        failed[b] = std::current_exception();
      }
  };
  std::vector<std::thread> helpers;
  for (int t = 1; t < T; ++t) helpers.emplace_back(build_share, t);
  build_share(0);
  for (auto& h : helpers) h.join();
  for (const auto& f : failed)  // the first world's error, as a serial build would give it
    if (f) std::rethrow_exception(f);
  for (int e : build_list)
    if (kept_.size() < capacity_) kept_.emplace(seeds[e], worlds[e]);
  for (int e = 0; e < E; ++e)
    if (first[e] >= 0) worlds[e] = worlds[first[e]];
  return worlds;
}

}  // namespace m2as::envs
