// Tests of trainers/vae/src/vae_checkpoint.cpp, the M²VAE checkpoints: an exact round trip of model, optimiser and
// generator, corrupt, missing or foreign files named in the error, the previous checkpoint kept
// beside the latest and the resume's fallback to it (docs/design.md#reliability).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/trainers/run/checkpoint_file.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

TEST(Checkpoint, RoundTripIsExact) {
  auto dir = fresh_dir("ckpt");
  torch::manual_seed(1);
  torch_modules::M2VAE model(torch_modules::M2VAEOptions({{"a", 3, torch_modules::Likelihood::kBernoulli}, {"b", 2}})
                                 .trunk_hidden({5})
                                 .fusion_hidden({4})
                                 .decoder_hidden({6})
                                 .fusion(torch_modules::Fusion::kMoPoE)
                                 .alpha(0.02));
  torch::optim::Adam opt(model->parameters(), 1e-3);
  auto loss = model->loss({torch::rand({4, 3}), torch::rand({4, 2})}, at::make_generator<at::CPUGeneratorImpl>(1));
  loss.total.backward();
  opt.step();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(42);
  at::randn({3}, gen);
  const auto path = (dir / "checkpoint.pt").string();
  save_vae_checkpoint(path, model, opt, gen, 5, "seed: 1\n");
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  auto ck = VaeCheckpoint::read(path);
  EXPECT_EQ(ck.epoch(), 5);
  EXPECT_EQ(ck.config_yaml(), "seed: 1\n");
  EXPECT_EQ(vae_options_to_yaml(ck.options()), vae_options_to_yaml(model->options()));
  auto restored = ck.make_model();
  auto a = model->named_parameters(), b = restored->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value(), b[p.key()])) << p.key();
  auto gen2 = at::make_generator<at::CPUGeneratorImpl>(0);
  ck.restore_generator(gen2);
  EXPECT_TRUE(torch::equal(at::randn({4}, gen), at::randn({4}, gen2)));
  torch::optim::Adam opt2(restored->parameters(), 1e-3);
  ck.restore_optimizer(opt2);
  // The step counts and moments came back: one more identical step gives identical weights.
  for (auto* o : {&opt, &opt2}) {
    o->zero_grad();
  }
  auto x = std::vector<torch::Tensor>{torch::rand({4, 3}), torch::rand({4, 2})};
  model->loss(x, at::make_generator<at::CPUGeneratorImpl>(9)).total.backward();
  restored->loss(x, at::make_generator<at::CPUGeneratorImpl>(9)).total.backward();
  opt.step();
  opt2.step();
  for (const auto& p : model->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), restored->named_parameters()[p.key()])) << p.key();
}

TEST(Checkpoint, CorruptMissingOrForeignFilesAreNamed) {
  auto dir = fresh_dir("ckpt_bad");
  const auto missing = (dir / "none.pt").string();
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(missing); }).find("none.pt: no such checkpoint"), std::string::npos);
  const auto garbage = (dir / "garbage.pt").string();
  std::ofstream(garbage) << "this is not a checkpoint";
  auto msg = error_of([&] { VaeCheckpoint::read(garbage); });
  EXPECT_NE(msg.find("garbage.pt: not a readable checkpoint file"), std::string::npos) << msg;
  // A truncated real checkpoint.
  torch::manual_seed(1);
  torch_modules::M2VAE model(
      torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({4}).fusion_hidden({4}).decoder_hidden({4}));
  torch::optim::Adam opt(model->parameters());
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  const auto good = (dir / "good.pt").string();
  save_vae_checkpoint(good, model, opt, gen, 1, "");
  auto bytes = read_text(good);
  const auto cut = (dir / "cut.pt").string();
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(cut); }).find("cut.pt"), std::string::npos);
  // A TorchScript file or another archive is not an M²VAE checkpoint.
  torch::serialize::OutputArchive other;
  other.write("x", torch::ones({2}));
  const auto foreign = (dir / "foreign.pt").string();
  other.save_to(foreign);
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(foreign); }).find("foreign.pt"), std::string::npos);
}

namespace {

// A small model's checkpoint at `epoch` (the weights differ per epoch).
void save_small(const std::string& path, int64_t epoch) {
  torch::manual_seed(static_cast<uint64_t>(epoch));
  torch_modules::M2VAE model(
      torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({4}).fusion_hidden({4}).decoder_hidden({4}));
  torch::optim::Adam opt(model->parameters());
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  save_vae_checkpoint(path, model, opt, gen, epoch, "");
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

void parse_vae(const std::string& bytes, const std::string& name) { VaeCheckpoint::from_bytes(bytes, name); }

}  // namespace

TEST(Checkpoint, EachSaveKeepsThePreviousOneAndTheBytesDependOnTheContentsOnly) {
  auto dir = fresh_dir("ckpt_previous");
  const auto path = (dir / "checkpoint.pt").string();
  save_small(path, 1);
  EXPECT_EQ(names_in(dir), std::vector<std::string>{"checkpoint.pt"});
  const std::string first = read_text(path);
  save_small(path, 2);
  save_small(path, 3);
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"checkpoint.previous.pt", "checkpoint.pt"}));
  EXPECT_EQ(previous_checkpoint_path(path), (dir / "checkpoint.previous.pt").string());
  EXPECT_EQ(VaeCheckpoint::read(path).epoch(), 3);
  EXPECT_EQ(VaeCheckpoint::read(previous_checkpoint_path(path)).epoch(), 2);
  // The same state saved again elsewhere gives the same bytes (no temporary name inside).
  const auto again = (dir / "again.pt").string();
  save_small(again, 1);
  EXPECT_TRUE(read_text(again) == first) << "two saves of one state differ";
}

TEST(Checkpoint, ResumeFallsBackToThePreviousOneWhenTheLatestIsDamaged) {
  auto dir = fresh_dir("ckpt_fallback");
  const auto path = (dir / "checkpoint.pt").string();
  save_small(path, 1);
  save_small(path, 2);
  // Intact: the latest.
  auto picked = pick_resume_checkpoint(path, parse_vae);
  EXPECT_EQ(picked.path, path);
  EXPECT_EQ(VaeCheckpoint::from_bytes(picked.bytes, picked.path).epoch(), 2);
  // One byte changed inside the latest's pickle: the previous, and the damaged file set aside.
  std::string bytes = read_text(path);
  const size_t pickle = bytes.find("\x80\x02");  // protocol 2: the start of a stored pickle
  ASSERT_NE(pickle, std::string::npos);
  bytes[pickle + 2] = static_cast<char>(bytes[pickle + 2] ^ 0x10);
  std::ofstream(path, std::ios::binary) << bytes;
  picked = pick_resume_checkpoint(path, parse_vae);
  EXPECT_EQ(picked.path, previous_checkpoint_path(path));
  EXPECT_EQ(VaeCheckpoint::from_bytes(picked.bytes, picked.path).epoch(), 1);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(read_text(dir / "checkpoint.damaged.pt") == bytes);
  // The next save does not keep the damaged file as the previous one.
  save_small(path, 2);
  EXPECT_EQ(VaeCheckpoint::read(previous_checkpoint_path(path)).epoch(), 1);
  // A latest cut short and a previous cut short: both named.
  for (const auto& p : {path, previous_checkpoint_path(path)}) {
    const std::string b = read_text(p);
    std::ofstream(p, std::ios::binary) << b.substr(0, b.size() - 100);
  }
  const std::string msg = error_of([&] { pick_resume_checkpoint(path, parse_vae); });
  EXPECT_NE(msg.find(path + ": cannot resume: the latest checkpoint does not read"), std::string::npos) << msg;
  EXPECT_NE(msg.find("checkpoint.previous.pt: not a readable checkpoint file"), std::string::npos) << msg;
  // No previous one: the latest's own error.
  auto lone = fresh_dir("ckpt_lone");
  const auto lone_path = (lone / "checkpoint.pt").string();
  std::ofstream(lone_path) << "garbage";
  EXPECT_NE(error_of([&] {
              pick_resume_checkpoint(lone_path, parse_vae);
            }).find(lone_path + ": not a readable checkpoint file"),
            std::string::npos);
}
