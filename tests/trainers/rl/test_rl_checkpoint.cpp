// Tests of trainers/rl/src/rl_checkpoint.cpp's class belief: a checkpoint of the per-subset form written before the
// class filter (docs/design.md#class-belief) loads as the filter of its single-modality classifiers, and a damaged one
// is refused with the file's name.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sstream>
#include <string>

#include "m2as/core/error.h"
#include "m2as/trainers/rl/rl_checkpoint.h"

using namespace m2as;
using namespace m2as::trainers;

namespace {

// An archive with the header RLCheckpoint::load reads and the per-subset belief of M = 2 modalities, C = 2, D = 1:
// entry s's means are (10 s, 20 s), entry 0 is unused, the prior (0.25, 0.75).
std::string old_form_bytes(bool damaged = false) {
  torch::serialize::OutputArchive a;
  a.write("format", c10::IValue(std::string("m2as-rl-checkpoint-1")));
  a.write("config", c10::IValue(std::string("")));
  a.write("round", c10::IValue(int64_t{3}));
  a.write("vae_options", c10::IValue(std::string("")));
  a.write("has_replay", c10::IValue(false));
  auto means = torch::zeros({4, 2, 1}, torch::kDouble);
  for (int s = 1; s < 4; ++s) means[s] = torch::tensor({{10.0 * s}, {20.0 * s}}, torch::kDouble);
  a.write("belief_means", means);
  a.write("belief_variances", torch::ones({damaged ? 3 : 4, 2, 1}, torch::kDouble));
  a.write("belief_log_priors", torch::log(torch::tensor({0.25, 0.75}, torch::kDouble)).expand({4, 2}).contiguous());
  std::ostringstream out;
  a.save_to(out);
  return out.str();
}

}  // namespace

TEST(RLCheckpointBelief, ThePerSubsetFormLoadsAsTheFilterOfItsSingleModalityClassifiers) {
  const auto ck = RLCheckpoint::from_bytes(old_form_bytes(), "old.pt");
  const auto belief = ck.class_belief();
  ASSERT_TRUE(belief.defined());
  ASSERT_EQ(belief.num_modalities(), 2);
  // Modality 0 is mask 1, modality 1 mask 2 (mask 3, the pair, is not a likelihood of the filter).
  EXPECT_TRUE(torch::equal(belief.by_modality()[0].means(), torch::tensor({{10.0}, {20.0}}, torch::kDouble)));
  EXPECT_TRUE(torch::equal(belief.by_modality()[1].means(), torch::tensor({{20.0}, {40.0}}, torch::kDouble)));
  EXPECT_TRUE(torch::allclose(belief.log_prior().exp(), torch::tensor({0.25, 0.75}, torch::kDouble)));
  try {
    RLCheckpoint::from_bytes(old_form_bytes(/*damaged=*/true), "bad.pt").class_belief();
    FAIL() << "a damaged belief was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pt: the class belief is damaged"), std::string::npos) << e.what();
  }
}
