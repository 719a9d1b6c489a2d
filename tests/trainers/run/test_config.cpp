// Tests of trainers/run/src/config.cpp, the YAML configs of docs/design.md#interfaces: unknown keys, wrong types
// and ranges named with the file, overrides of nested keys, missing or broken files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain.h"
#include "test_util.h"
#include "trainers/pretrain_util.h"

using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::small_mog;

TEST(Config, UnknownKeyIsNamedWithTheFile) {
  auto c = Config::parse("train: {epohcs: 3}\n", "configs/x.yaml");
  auto msg = error_of([&] { read_pretrain_config(c); });
  EXPECT_NE(msg.find("configs/x.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'train.epohcs'"), std::string::npos) << msg;
}

TEST(Config, WrongTypeAndOutOfRangeNameTheKey) {
  auto c1 = Config::parse("train: {epochs: many}\n", "a.yaml");
  auto m1 = error_of([&] { read_pretrain_config(c1); });
  EXPECT_NE(m1.find("key 'train.epochs': expected a positive integer, got 'many'"), std::string::npos) << m1;
  auto c2 = Config::parse("train: {batch_size: -3}\n", "a.yaml");
  auto m2 = error_of([&] { read_pretrain_config(c2); });
  EXPECT_NE(m2.find("key 'train.batch_size': expected a positive integer, got '-3'"), std::string::npos) << m2;
  auto c3 = Config::parse("model: {fusion: sum}\n", "a.yaml");
  auto m3 = error_of([&] { read_pretrain_config(c3); });
  EXPECT_NE(m3.find("key 'model.fusion': expected one of m2vae, poe, mopoe, got 'sum'"), std::string::npos) << m3;
  auto c4 = Config::parse("model: {trunk_hidden: [64, x]}\n", "a.yaml");
  EXPECT_NE(error_of([&] { read_pretrain_config(c4); }).find("model.trunk_hidden"), std::string::npos);
  auto c5 = Config::parse("data: {test_fraction: 0.9}\n", "a.yaml");
  EXPECT_NE(error_of([&] { read_pretrain_config(c5); }).find("data.test_fraction"), std::string::npos);
}

TEST(Config, OverridesSetNestedKeysAndAreChecked) {
  auto c = small_mog();
  c.apply_override("train.epochs=7");
  c.apply_override("model.likelihood.a=bernoulli");
  auto p = read_pretrain_config(c);
  EXPECT_EQ(p.train.epochs(), 7);
  EXPECT_EQ(p.likelihood.at("a"), torch_modules::Likelihood::kBernoulli);
  EXPECT_NE(p.resolved_yaml.find("epochs: 7"), std::string::npos);
  EXPECT_NE(p.resolved_yaml.find("alpha: 0.01"), std::string::npos);  // defaults filled in
  auto bad = small_mog();
  EXPECT_NE(error_of([&] { bad.apply_override("train.epochs"); }).find("expected key=value"), std::string::npos);
  auto typo = small_mog();
  typo.apply_override("train.lr_decay=0.5");
  EXPECT_NE(error_of([&] { read_pretrain_config(typo); }).find("'train.lr_decay'"), std::string::npos);
}

TEST(Config, MissingOrBrokenFileIsNamed) {
  EXPECT_NE(error_of([] { Config::load("/nonexistent/m2as.yaml"); }).find("/nonexistent/m2as.yaml"), std::string::npos);
  auto dir = fresh_dir("cfg");
  std::ofstream(dir / "bad.yaml") << "train: [1, 2\n";
  auto msg = error_of([&] { Config::load((dir / "bad.yaml").string()); });
  EXPECT_NE(msg.find("bad.yaml: not valid YAML"), std::string::npos) << msg;
}

TEST(Config, AKeyGivenTwiceIsRefusedWithItsLine) {
  // yaml-cpp would read the first `train:` map and drop the second without a word.
  const auto msg = error_of(
      [] { Config::parse("seed: 1\ntrain: {epochs: 2}\nmodel: {latent_dim: 2}\ntrain: {epochs: 9}\n", "c.yaml"); });
  EXPECT_NE(msg.find("c.yaml: key 'train' appears twice (again on line 4)"), std::string::npos) << msg;
  const auto nested = error_of([] { Config::parse("train:\n  epochs: 2\n  lr: 0.1\n  epochs: 3\n", "c.yaml"); });
  EXPECT_NE(nested.find("key 'train.epochs' appears twice"), std::string::npos) << nested;
  EXPECT_NO_THROW(Config::parse("a: {x: 1}\nb: {x: 1}\nlist: [{x: 1}, {x: 2}]\n", "c.yaml"));
}

TEST(Config, AnEmptyFileAndAbsurdCountsAreRefused) {
  const auto dir = fresh_dir("config_empty");
  std::ofstream(dir / "empty.yaml") << "\n  \n";
  EXPECT_NE(error_of([&] { Config::load((dir / "empty.yaml").string()); }).find("the configuration file is empty"),
            std::string::npos);
  auto c = small_mog("");
  c.apply_override("data.samples=1000000000000");
  const auto msg = error_of([&] { read_pretrain_config(c); });
  EXPECT_NE(msg.find("key 'data.samples': 1000000000000 would need about"), std::string::npos) << msg;
}

// `base:` (docs/commands.md#config-files): the base's keys, the file's own laid onto them map by map; a missing base or
// a cycle is named.
TEST(Config, ABaseFileIsReadFirstAndTheFilesOwnKeysWin) {
  const auto dir = fresh_dir("config_base");
  std::filesystem::create_directories(dir / "sub");
  std::ofstream(dir / "root.yaml") << "seed: 1\ntrain: {epochs: 2, lr: 0.1}\nmodel: {trunk_hidden: [8, 8]}\n";
  std::ofstream(dir / "sub" / "mid.yaml") << "base: ../root.yaml\ntrain: {epochs: 5}\n";
  std::ofstream(dir / "leaf.yaml") << "base: sub/mid.yaml\nmodel: {trunk_hidden: [4]}\nseed: 3\n";
  auto c = Config::load((dir / "leaf.yaml").string());
  EXPECT_EQ(c.get_int("seed", 0), 3);
  EXPECT_EQ(c.get_int("train.epochs", 0), 5);                                      // mid's
  EXPECT_DOUBLE_EQ(c.get_double("train.lr", 0), 0.1);                              // root's, beside mid's epochs
  EXPECT_EQ(c.get_int_list("model.trunk_hidden", {}), (std::vector<int64_t>{4}));  // a list replaces
  EXPECT_FALSE(c.has("base"));
  EXPECT_NO_THROW(c.check_no_unknown_keys());
  EXPECT_EQ(c.source(), (dir / "leaf.yaml").string());
  std::ofstream(dir / "lost.yaml") << "base: nowhere.yaml\n";
  const auto lost = error_of([&] { Config::load((dir / "lost.yaml").string()); });
  EXPECT_NE(lost.find("lost.yaml: key 'base': "), std::string::npos) << lost;
  EXPECT_NE(lost.find("nowhere.yaml does not exist"), std::string::npos) << lost;
  std::ofstream(dir / "a.yaml") << "base: b.yaml\n";
  std::ofstream(dir / "b.yaml") << "base: a.yaml\n";
  EXPECT_NE(error_of([&] { Config::load((dir / "a.yaml").string()); }).find("the bases form a cycle"),
            std::string::npos);
  std::ofstream(dir / "device.yaml") << "base: /dev/zero\n";  // would never end if read
  EXPECT_NE(error_of([&] { Config::load((dir / "device.yaml").string()); }).find("is not a configuration file"),
            std::string::npos);
  std::ofstream(dir / "folder.yaml") << "base: sub\n";
  EXPECT_NE(error_of([&] { Config::load((dir / "folder.yaml").string()); }).find("is not a configuration file"),
            std::string::npos);
  std::ofstream(dir / "list.yaml") << "base: [x.yaml]\n";
  EXPECT_NE(error_of([&] { Config::load((dir / "list.yaml").string()); }).find("expected the path of another"),
            std::string::npos);
}
