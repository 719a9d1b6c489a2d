// Tests of envs/perceived/src/env_data.cpp, the `env` data set of docs/design.md#data-sets: shapes, key order, labels,
// value range, balance, determinism, progress and bad options.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/env_data.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::envs;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;

namespace {

EnvDataOptions small_data(uint64_t seed = 5) { return EnvDataOptions().samples(400).worlds(8).seed(seed); }

/// make_env_dataset(WorldOptions(), small_data()), made once per process (the tests only read it).
const std::pair<data::Dataset, data::Dataset>& small_dataset() {
  static const auto sets = make_env_dataset(WorldOptions(), small_data());
  return sets;
}

}  // namespace

TEST(EnvData, KeysShapesLabelsAndValuesFollowTheStoredForm) {
  const auto& [train, test] = small_dataset();
  EXPECT_EQ(train.size() + test.size(), 400);
  EXPECT_EQ(test.size(), 40);
  for (const auto* ds : {&train, &test}) {
    ASSERT_EQ(ds->modalities, (std::vector<std::string>{"camera", "lidar", "proximity"}));
    EXPECT_EQ(ds->dim("camera"), 96);
    EXPECT_EQ(ds->dim("lidar"), 64);
    EXPECT_EQ(ds->dim("proximity"), 64);
    for (const auto& name : ds->modalities) {
      const auto& x = ds->inputs.at(name);
      EXPECT_EQ(x.scalar_type(), torch::kFloat32);
      EXPECT_EQ(x.size(0), ds->size());
      EXPECT_GE(x.min().item<float>(), 0.0f) << name;
      EXPECT_LE(x.max().item<float>(), 1.0f) << name;
    }
    EXPECT_EQ(ds->labels.scalar_type(), torch::kInt64);
    EXPECT_GE(ds->labels.min().item<int64_t>(), 0);
    EXPECT_LT(ds->labels.max().item<int64_t>(), 4);
    ds->validate("env data");
  }
  // The stored form keeps the key order: camera, lidar, proximity, then label.
  auto dir = fresh_dir("env_data_store");
  data::save_dataset(train, (dir / "train.pt").string());
  EXPECT_EQ(data::load_dataset((dir / "train.pt").string()).modalities, train.modalities);
  fs::remove_all(dir);
}

TEST(EnvData, ClassesAreBalanced) {
  const auto& train = small_dataset().first;
  const auto counts = torch::bincount(train.labels, {}, 4);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(counts[c].item<int64_t>(), train.size() / 4, 8) << "class " << c;
  // Unbalanced: classes as make_world draws them, still every class present.
  const auto [u, _] = make_env_dataset(WorldOptions(), small_data().balanced(false));
  const auto uc = torch::bincount(u.labels, {}, 4);
  for (int c = 0; c < 4; ++c) EXPECT_GT(uc[c].item<int64_t>(), 20) << "class " << c;
}

TEST(EnvData, SameSeedSameTensorsOtherSeedOtherTensors) {
  const auto& a = small_dataset();  // seed 5
  const auto b = make_env_dataset(WorldOptions(), small_data(5));
  const auto c = make_env_dataset(WorldOptions(), small_data(6));
  for (const auto& name : a.first.modalities) {
    EXPECT_TRUE(torch::equal(a.first.inputs.at(name), b.first.inputs.at(name))) << name;
    EXPECT_TRUE(torch::equal(a.second.inputs.at(name), b.second.inputs.at(name))) << name;
    EXPECT_FALSE(torch::equal(a.first.inputs.at(name), c.first.inputs.at(name))) << name;
  }
  EXPECT_TRUE(torch::equal(a.first.labels, b.first.labels));
}

TEST(EnvData, ProgressCountsUpToTheTotal) {
  std::vector<int64_t> done;
  make_env_dataset(WorldOptions(), small_data(), [&](int64_t d, int64_t total) {
    EXPECT_EQ(total, 400);
    done.push_back(d);
  });
  ASSERT_EQ(done.size(), 8u);  // once per world
  EXPECT_TRUE(std::is_sorted(done.begin(), done.end()));
  EXPECT_EQ(done.back(), 400);
}

TEST(EnvData, BadOptionsNameTheKey) {
  EXPECT_NE(error_of([] { make_env_dataset(WorldOptions(), small_data().worlds(1)); }).find("'worlds'"),
            std::string::npos);
  EXPECT_NE(error_of([] { make_env_dataset(WorldOptions(), small_data().test_fraction(0.0)); }).find("'test_fraction'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              make_env_dataset(WorldOptions().objects(ObjectOptions().count(0)), small_data());
            }).find("'objects.count'"),
            std::string::npos);
  // No room: 300 objects in an 8 m x 8 m map; the error says which world gave up.
  const auto msg = error_of([] {
    make_env_dataset(WorldOptions().objects(ObjectOptions().count(300).max_attempts(20)),
                     small_data().max_world_failures(2));
  });
  EXPECT_NE(msg.find("objects.count"), std::string::npos) << msg;
  EXPECT_NE(msg.find("world 0 failed 2 times"), std::string::npos) << msg;
}
