// The `env` data set of docs/design.md#data-sets (see env_data.h for how it is drawn).
#include "m2as/envs/perceived/env_data.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/envs/world/ros_map.h"

namespace m2as::envs {
namespace {

[[noreturn]] void bad(const std::string& where, const std::string& key, const std::string& expected, double got) {
  throw key_error(where, key, expected, got);
}

/// Rows of one split being filled: per modality a row-major [rows, D_m] buffer, and labels.
struct SplitBuffer {
  std::vector<std::vector<float>> inputs;  // in kModalities order
  std::vector<int64_t> labels;
};

/// `total` spread over `parts` as evenly as possible: part i gets total / parts, plus one for
/// the first total % parts parts.
int64_t share(int64_t total, int64_t parts, int64_t i) { return total / parts + (i < total % parts ? 1 : 0); }

/// The world of world index w, redrawn on failure (see env_data.h).
World build_world(const std::optional<GridMap>& map, const WorldOptions& options, const EnvDataOptions& o, int64_t w) {
  const uint64_t world_seed = derive_seed(o.seed(), static_cast<uint64_t>(w));
  for (int a = 0;; ++a) {
    const uint64_t seed = derive_seed(world_seed, static_cast<uint64_t>(a));
    try {
      return map ? make_world(*map, options, seed) : make_world(options, seed);
    } catch (const Error& e) {
      if (a + 1 >= o.max_world_failures()) {
        std::ostringstream msg;
        msg << e.what() << " (env data: world " << w << " failed " << o.max_world_failures()
            << " times; give the objects more room or fewer objects)";
        throw Error(msg.str());
      }
    }
  }
}

data::Dataset to_dataset(SplitBuffer& b, const SensorOptions& sensors, uint64_t shuffle_seed) {
  data::Dataset ds;
  const auto n = static_cast<int64_t>(b.labels.size());
  for (size_t m = 0; m < kModalities.size(); ++m) {
    const std::string name = modality_name(kModalities[m]);
    ds.modalities.push_back(name);
    ds.inputs[name] = torch::from_blob(b.inputs[m].data(), {n, sensors.dim(kModalities[m])}, torch::kFloat32).clone();
  }
  ds.labels = torch::from_blob(b.labels.data(), {n}, torch::kInt64).clone();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(shuffle_seed);
  return ds.select(torch::randperm(n, gen));
}

}  // namespace

void EnvDataOptions::validate(const std::string& where) const {
  if (!(test_fraction() > 0.0 && test_fraction() <= 0.5))
    bad(where, "test_fraction", "a number in (0, 0.5]", test_fraction());
  if (samples() < 2) bad(where, "samples", "at least 2 (a train and a test sample)", static_cast<double>(samples()));
  if (worlds() < 2)
    bad(where, "worlds", "at least 2 (train and test come from different worlds)", static_cast<double>(worlds()));
  if (max_world_failures() < 1) bad(where, "max_world_failures", "a positive integer", max_world_failures());
}

std::pair<data::Dataset, data::Dataset> make_env_dataset(const WorldOptions& world_options, const EnvDataOptions& o,
                                                         const EnvDataProgress& progress) {
  world_options.validate();
  o.validate();
  const int64_t test_worlds = std::max<int64_t>(1, std::llround(o.worlds() * o.test_fraction()));
  const int64_t train_worlds = o.worlds() - test_worlds;
  const int64_t n_test = std::max<int64_t>(1, std::llround(o.samples() * o.test_fraction()));
  const int64_t n_train = o.samples() - n_test;
  if (n_train < 1)
    bad("env data options", "samples", "enough samples for a train split", static_cast<double>(o.samples()));

  std::optional<GridMap> map;
  if (!world_options.map_yaml().empty()) map = load_ros_map(world_options.map_yaml());
  const int count = world_options.objects().count();
  const int C = world_options.classes().size();
  const SensorOptions& sensors = world_options.sensors();

  SplitBuffer splits[2];  // 0 train, 1 test
  for (int s = 0; s < 2; ++s) {
    const int64_t rows = s == 0 ? n_train : n_test;
    for (Modality m : kModalities) {
      splits[s].inputs.emplace_back();
      splits[s].inputs.back().reserve(static_cast<size_t>(rows * sensors.dim(m)));
    }
    splits[s].labels.reserve(static_cast<size_t>(rows));
  }

  int64_t done = 0;
  for (int64_t w = 0; w < o.worlds(); ++w) {
    const bool test = w < test_worlds;
    const int64_t quota = test ? share(n_test, test_worlds, w) : share(n_train, train_worlds, w - test_worlds);
    if (quota == 0) continue;
    WorldOptions options = world_options;
    if (o.balanced()) {
      std::vector<int> ids(count);
      for (int n = 0; n < count; ++n) ids[n] = static_cast<int>((n + w) % C);
      options.objects().class_ids(ids);
    }
    const World world = build_world(map, options, o, w);
    // Streams 0..2 of a world's seed are its map, objects and robots; 3 is for sampling.
    Rng rng(derive_seed(derive_seed(derive_seed(o.seed(), static_cast<uint64_t>(w)), 0), 3));
    SplitBuffer& out = splits[test ? 1 : 0];
    const auto start = static_cast<int>(rng.uniform_int(static_cast<uint64_t>(count)));
    for (int64_t i = 0; i < quota; ++i) {
      const int object = o.balanced() ? static_cast<int>((start + i) % count)
                                      : static_cast<int>(rng.uniform_int(static_cast<uint64_t>(count)));
      for (size_t m = 0; m < kModalities.size(); ++m) {
        const Observation obs = observe(world, kModalities[m], object, rng);
        out.inputs[m].insert(out.inputs[m].end(), obs.reading.begin(), obs.reading.end());
      }
      out.labels.push_back(world.objects[object].class_id);
    }
    done += quota;
    if (progress) progress(done, o.samples());
  }
  return {to_dataset(splits[0], sensors, derive_seed(o.seed(), 1ull << 32)),
          to_dataset(splits[1], sensors, derive_seed(o.seed(), (1ull << 32) + 1))};
}

}  // namespace m2as::envs
