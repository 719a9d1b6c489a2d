// The perceived environment's world cache of docs/design.md#perceived-environment (PerceivedEnv::keep_worlds): the
// worlds of a reset built side by side on LibTorch's threads, and pristine copies kept by seed for evaluations that
// play the same seeds again. A world depends on its seed only (docs/design.md#reproducibility), so neither the
// threads nor the copies change a figure, only the time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "m2as/envs/world/world.h"

namespace m2as::envs {

/// Example: `WorldCache cache(WorldOptions(), std::nullopt); cache.keep(8); auto w = cache.worlds_for({1, 2});`.
class WorldCache {
 public:
  /// Builds worlds make_world(map, options, seed) when `map` is given, else make_world(options, seed).
  explicit WorldCache(WorldOptions options, std::optional<GridMap> map = std::nullopt);

  /// Keeps up to `capacity` of the worlds built from now on, by seed; 0 keeps none and forgets
  /// those kept. A kept world holds its distance fields, about 1.1 MB at the default sizes.
  void keep(size_t capacity);
  size_t capacity() const { return capacity_; }
  /// How many worlds are kept.
  size_t size() const { return kept_.size(); }
  /// Whether the world of `seed` is kept.
  bool contains(uint64_t seed) const { return kept_.count(seed) != 0; }

  /// The world of every seed: a copy of a kept one, or built (each distinct seed once, side by
  /// side on at::get_num_threads() threads, the same worlds for any thread count) and then kept
  /// while there is room. A build's error is the first world's, as a serial build would give it.
  std::vector<World> worlds_for(const std::vector<uint64_t>& seeds);

 private:
  World build(uint64_t seed) const;

  WorldOptions options_;
  std::optional<GridMap> map_;
  std::unordered_map<uint64_t, World> kept_;  // pristine worlds by seed
  size_t capacity_ = 0;
};

}  // namespace m2as::envs
