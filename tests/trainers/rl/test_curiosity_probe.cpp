// Tests of trainers/rl/src/curiosity_probe.cpp's probe of what the embeddings hold (docs/design.md#curiosity): an ICM
// whose features are its input (one linear layer set to the identity, ELU of non-negative readings) is probed as the
// naive Bayes on the readings themselves, each modality padded to the ICM's input in the M²VAE's order; the M²VAE's
// side is the same probe on its encoders' means; an ICM of other sizes is refused.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/rl/curiosity_probe.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"
#include "torch_util.h"
#include "trainers/train_util.h"

using namespace m2as;
using namespace m2as::trainers;
using trainers::EmbeddingProbe;

namespace {

class ClassProbe : public m2as::testing::OneThread {};

double naive_bayes(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& tx, const torch::Tensor& ty) {
  torch_modules::GaussianNaiveBayes probe;
  probe.fit(x, y, std::max(y.max().item<int64_t>(), ty.max().item<int64_t>()) + 1);
  return probe.accuracy(tx, ty);
}

}  // namespace

TEST_F(ClassProbe, IsTheNaiveBayesOfEachEmbeddingOnTheTestSplit) {
  const auto& tiny = m2as::testing::tiny_vae();
  auto vae = VaeCheckpoint::read(tiny.path).make_model();
  vae->eval();
  const auto train = data::load_dataset((tiny.data_dir / "train.pt").string());
  const auto test = data::load_dataset((tiny.data_dir / "test.pt").string());
  // φ(o) = ELU(o): the readings (camera 96, lidar 64, proximity 64 values) padded to 96, the head one-hot ignored.
  const int64_t X = 96, M = 3;
  torch_modules::ICM icm(torch_modules::ICMOptions(X, 9, M).encoder_hidden({}).feature_dim(X));
  {
    torch::NoGradGuard no_grad;
    auto params = icm->named_parameters();
    ASSERT_TRUE(params.contains("encoder.0.weight") && params.contains("encoder.0.bias"));
    params["encoder.0.weight"].zero_().slice(1, 0, X).copy_(torch::eye(X));
    params["encoder.0.bias"].zero_();
  }
  const auto p = probe_embeddings(vae, icm, train, test);
  ASSERT_EQ(p.modalities, vae->modality_names());
  const auto names = vae->modality_names();
  const auto padded = [&](const data::Dataset& ds, size_t m) {
    const auto x = ds.inputs.at(names[m]);
    auto out = torch::zeros({ds.size(), X});
    out.slice(1, 0, x.size(1)).copy_(x);
    return torch::elu(out);
  };
  std::vector<torch::Tensor> all_train, all_test;
  for (size_t m = 0; m < names.size(); ++m) {
    SCOPED_TRACE(names[m]);
    EXPECT_NEAR(p.icm[m], naive_bayes(padded(train, m), train.labels, padded(test, m), test.labels), 1e-12);
    all_train.push_back(padded(train, m)), all_test.push_back(padded(test, m));
    torch::NoGradGuard no_grad;
    const auto mu = [&](const data::Dataset& ds) {
      std::vector<torch::Tensor> x;
      for (const auto& n : names) x.push_back(ds.inputs.at(n));
      return vae->encode(torch_modules::SubsetMask{1u << m}, x).mu;
    };
    EXPECT_NEAR(p.vae[m], naive_bayes(mu(train), train.labels, mu(test), test.labels), 1e-12);
    EXPECT_TRUE(p.vae[m] >= 0 && p.vae[m] <= 1);
  }
  EXPECT_NEAR(p.icm_all, naive_bayes(torch::cat(all_train, 1), train.labels, torch::cat(all_test, 1), test.labels),
              1e-12);
  EXPECT_TRUE(p.vae_fused >= 0 && p.vae_fused <= 1 && p.vae_all >= 0 && p.vae_all <= 1);
}

TEST_F(ClassProbe, AnICMOfOtherSizesIsRefused) {
  const auto& tiny = m2as::testing::tiny_vae();
  auto vae = VaeCheckpoint::read(tiny.path).make_model();
  const auto train = data::load_dataset((tiny.data_dir / "train.pt").string());
  torch_modules::ICM two_heads(torch_modules::ICMOptions(96, 9, 2));
  const auto heads = m2as::testing::error_of([&] { probe_embeddings(vae, two_heads, train, train); });
  EXPECT_NE(heads.find("the ICM has 2 heads, the M²VAE 3 modalities"), std::string::npos) << heads;
  torch_modules::ICM narrow(torch_modules::ICMOptions(64, 9, 3));
  const auto size = m2as::testing::error_of([&] { probe_embeddings(vae, narrow, train, train); });
  EXPECT_NE(size.find("the ICM takes 64 values, modality 'camera' reads 96"), std::string::npos) << size;
}
