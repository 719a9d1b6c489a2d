// Tests of torch_modules/src/m2vae.cpp, the M²VAE of docs/design.md#m2vae: its modules, β, the loss as the
// weighted sum of its terms, which parameters each term reaches, the fusion rules, in-place
// fusion and bad options.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "m2as/torch_modules/gaussian.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/torch_modules/subsets.h"

using namespace m2as;

namespace {

torch_modules::M2VAEOptions small_options(int M,
                                          torch_modules::Fusion fusion = torch_modules::Fusion::kSubsetEncoders) {
  std::vector<torch_modules::ModalitySpec> mods;
  const char* names[] = {"a", "b", "c"};
  for (int m = 0; m < M; ++m) mods.push_back({names[m], 3 + m, torch_modules::Likelihood::kGaussian});
  return torch_modules::M2VAEOptions(mods).trunk_hidden({8}).fusion_hidden({6}).decoder_hidden({7}).fusion(fusion);
}

std::vector<torch::Tensor> random_batch(const torch_modules::M2VAE& vae, int64_t B, uint64_t seed) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  std::vector<torch::Tensor> x;
  for (const auto& m : vae->options().modalities()) x.push_back(at::rand({B, m.size}, gen));
  return x;
}

// Parameters whose name starts with `prefix` got a non-zero gradient.
bool has_grad(const torch_modules::M2VAE& vae, const std::string& prefix) {
  bool any = false;
  for (const auto& p : vae->named_parameters()) {
    if (p.key().rfind(prefix, 0) != 0) continue;
    if (p.value().grad().defined() && p.value().grad().abs().sum().item<double>() > 0) any = true;
  }
  return any;
}

}  // namespace

TEST(M2VAE, HasOneHeadPerSubsetAndSharedTrunksAndDecoders) {
  torch_modules::M2VAE vae(small_options(3));
  std::set<std::string> modules;
  for (const auto& c : vae->named_children()) modules.insert(c.key());
  EXPECT_EQ(modules,
            (std::set<std::string>{"trunk_a", "trunk_b", "trunk_c", "head_a", "head_b", "head_c", "head_a_b",
                                   "head_a_c", "head_b_c", "head_a_b_c", "decoder_a", "decoder_b", "decoder_c"}));
  // Head of a_b_c takes the three trunk outputs (3 x 8) and gives mu, logvar (2 x 2).
  auto first = vae->head(vae->subset_index(0b111))[0]->as<torch::nn::Linear>();
  EXPECT_EQ(first->weight.sizes(), (c10::IntArrayRef{6, 24}));
  torch_modules::M2VAE poe(small_options(3, torch_modules::Fusion::kPoE));
  int64_t heads = 0;
  for (const auto& c : poe->named_children()) heads += c.key().rfind("head_", 0) == 0;
  EXPECT_EQ(heads, 3);
}

TEST(M2VAE, BetaIsNormalisedByInputSize) {
  torch_modules::M2VAE vae(
      torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 64}, {"proximity", 64}}).beta_norm(0.01));
  EXPECT_DOUBLE_EQ(vae->beta(0b011), 0.01 * 160 / 2);
  EXPECT_DOUBLE_EQ(vae->beta(0b111), 0.01 * 224 / 2);
}

TEST(M2VAE, LossIsWeightedSumOfItsTerms) {
  for (auto weighting : {torch_modules::Weighting::kDerived, torch_modules::Weighting::kUniform}) {
    torch::manual_seed(1);
    torch_modules::M2VAE vae(small_options(3).alpha(0.3).weighting(weighting).reencode_weight(0.2));
    auto x = random_batch(vae, 5, 2);
    auto loss = vae->loss(x, at::make_generator<at::CPUGeneratorImpl>(3));
    ASSERT_EQ(loss.total.dim(), 0);
    EXPECT_TRUE(loss.total.requires_grad());
    // Rebuild by hand: Σ_S w_S (−ELBO_S + α Σ_A KL(S‖A) + λ_re reencode_S).
    const double w[] = {1. / 3, 1. / 3, 1. / 3, 1. / 6, 1. / 6, 1. / 6, 1. / 3};
    double hand = 0;
    for (size_t i = 0; i < vae->subsets().size(); ++i) {
      const auto& n = vae->subset_names()[i];
      double block = -loss.terms.at("elbo/" + n).item<double>() + 0.2 * loss.terms.at("reencode/" + n).item<double>();
      for (auto [b, a] : torch_modules::mutual_pairs(3))
        if (vae->subset_name(b) == n)
          block += 0.3 * loss.terms.at("mutual/" + n + "|" + vae->subset_name(a)).item<double>();
      hand += (weighting == torch_modules::Weighting::kDerived ? w[i] : 1.0) * block;
    }
    EXPECT_NEAR(loss.total.item<double>(), hand, 1e-5 * std::abs(hand));
    // ELBO_S = −recon_S − β_S KL_S.
    const double beta_ab = vae->beta(0b011);
    EXPECT_NEAR(loss.terms.at("elbo/a_b").item<double>(),
                -loss.terms.at("recon/a_b").item<double>() - beta_ab * loss.terms.at("kl/a_b").item<double>(), 1e-5);
  }
}

TEST(M2VAE, UnimodalElboReachesOnlyItsModalitysParameters) {
  torch::manual_seed(2);
  torch_modules::M2VAE vae(small_options(2));
  auto loss = vae->loss(random_batch(vae, 4, 5), at::make_generator<at::CPUGeneratorImpl>(1));
  loss.terms.at("elbo/a").backward();
  EXPECT_TRUE(has_grad(vae, "trunk_a"));
  EXPECT_TRUE(has_grad(vae, "head_a."));
  EXPECT_TRUE(has_grad(vae, "decoder_a"));
  EXPECT_FALSE(has_grad(vae, "trunk_b"));
  EXPECT_FALSE(has_grad(vae, "head_b"));
  EXPECT_FALSE(has_grad(vae, "head_a_b"));
  EXPECT_FALSE(has_grad(vae, "decoder_b"));
}

TEST(M2VAE, JointElboReachesJointHeadAndBothDecodersOnly) {
  torch::manual_seed(2);
  torch_modules::M2VAE vae(small_options(2));
  auto loss = vae->loss(random_batch(vae, 4, 5), at::make_generator<at::CPUGeneratorImpl>(1));
  loss.terms.at("elbo/a_b").backward();
  EXPECT_TRUE(has_grad(vae, "trunk_a"));
  EXPECT_TRUE(has_grad(vae, "trunk_b"));
  EXPECT_TRUE(has_grad(vae, "head_a_b"));
  EXPECT_TRUE(has_grad(vae, "decoder_a"));
  EXPECT_TRUE(has_grad(vae, "decoder_b"));
  EXPECT_FALSE(has_grad(vae, "head_a."));
  EXPECT_FALSE(has_grad(vae, "head_b."));
}

TEST(M2VAE, MutualTermReachesBothEncodersAndNoDecoder) {
  torch::manual_seed(2);
  torch_modules::M2VAE vae(small_options(2));
  auto loss = vae->loss(random_batch(vae, 4, 5), at::make_generator<at::CPUGeneratorImpl>(1));
  loss.terms.at("mutual/a_b|a").backward();
  EXPECT_TRUE(has_grad(vae, "trunk_a"));
  EXPECT_TRUE(has_grad(vae, "trunk_b"));
  EXPECT_TRUE(has_grad(vae, "head_a_b"));
  EXPECT_TRUE(has_grad(vae, "head_a."));
  EXPECT_FALSE(has_grad(vae, "head_b."));
  EXPECT_FALSE(has_grad(vae, "decoder_a"));
  EXPECT_FALSE(has_grad(vae, "decoder_b"));
}

TEST(M2VAE, ReencodingTermReachesDecodersAndItsSubsetEncoder) {
  torch::manual_seed(2);
  torch_modules::M2VAE vae(small_options(2).reencode_weight(0.1));
  auto loss = vae->loss(random_batch(vae, 4, 5), at::make_generator<at::CPUGeneratorImpl>(1));
  loss.terms.at("reencode/a").backward();
  EXPECT_TRUE(has_grad(vae, "trunk_a"));
  EXPECT_TRUE(has_grad(vae, "head_a."));
  EXPECT_TRUE(has_grad(vae, "decoder_a"));
  EXPECT_FALSE(has_grad(vae, "trunk_b"));
  EXPECT_FALSE(has_grad(vae, "decoder_b"));
  EXPECT_FALSE(has_grad(vae, "head_a_b"));
}

TEST(M2VAE, MissingModalityEncoderGetsNoGradient) {
  torch::manual_seed(3);
  torch_modules::M2VAE vae(small_options(3));
  auto x = random_batch(vae, 4, 1);
  auto q = vae->encode(0b101, {x[0], torch::Tensor(), x[2]});  // a_c: b is missing
  (q.mu.sum() + q.logvar.sum()).backward();
  EXPECT_TRUE(has_grad(vae, "head_a_c"));
  EXPECT_FALSE(has_grad(vae, "trunk_b"));
  EXPECT_FALSE(has_grad(vae, "head_a_b_c"));
}

TEST(M2VAE, PoEAndMoPoEEncodersFollowTheirFusionRule) {
  torch::manual_seed(4);
  torch_modules::M2VAE poe(small_options(2, torch_modules::Fusion::kPoE));
  auto x = random_batch(poe, 3, 9);
  auto qa = poe->encode(0b01, x), qb = poe->encode(0b10, x), qab = poe->encode(0b11, x);
  // Unimodal PoE posteriors are expert × prior; the pair is the product of both experts × prior.
  auto ea = poe->head(0)[0]->as<torch::nn::Linear>();  // just to be sure heads exist
  ASSERT_TRUE(ea);
  // Recover the raw experts from the unimodal posteriors: precision_expert = precision − 1.
  auto pa = (-qa.logvar).exp() - 1, pb = (-qb.logvar).exp() - 1;
  auto mua = qa.mu * (pa + 1) / pa, mub = qb.mu * (pb + 1) / pb;
  auto hand = torch_modules::product_of_experts({{mua, -pa.log()}, {mub, -pb.log()}}, true);
  EXPECT_TRUE(torch::allclose(qab.mu, hand.mu, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(qab.logvar, hand.logvar, 1e-4, 1e-5));

  torch::manual_seed(4);
  torch_modules::M2VAE mopoe(small_options(2, torch_modules::Fusion::kMoPoE));
  auto ma = mopoe->encode(0b01, x), mb = mopoe->encode(0b10, x), mab = mopoe->encode(0b11, x);
  auto pma = (-ma.logvar).exp() - 1, pmb = (-mb.logvar).exp() - 1;
  auto pair = torch_modules::product_of_experts(
      {{ma.mu * (pma + 1) / pma, -pma.log()}, {mb.mu * (pmb + 1) / pmb, -pmb.log()}}, true);
  auto mix = torch_modules::moment_matched_mixture({ma, mb, pair});
  EXPECT_TRUE(torch::allclose(mab.mu, mix.mu, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(mab.logvar, mix.logvar, 1e-4, 1e-5));
}

TEST(InPlaceFusion, UsesUnionEncoder) {
  torch::manual_seed(5);
  torch_modules::M2VAE vae(small_options(3));
  torch::NoGradGuard no_grad;
  auto x = random_batch(vae, 4, 3);
  auto mu = torch::randn({4, 2});
  // Rows: nothing seen; seen by a; seen by a and c; seen by b (observed by b again).
  auto seen = torch::tensor({0, 0b001, 0b101, 0b010}, torch::kLong);
  auto fused = vae->fuse(mu, seen, /*modality=*/1, x[1]);
  auto dec = [&](int m) { return vae->decode(m, mu); };
  auto expect_row = [&](int row, torch_modules::SubsetMask s) {
    std::vector<torch::Tensor> in(3);
    for (int m : torch_modules::subset_members(s)) in[m] = (m == 1 ? x[1] : dec(m)).slice(0, row, row + 1);
    auto q = vae->encode(s, in);
    EXPECT_TRUE(torch::allclose(fused.mu[row], q.mu[0], 1e-5, 1e-6)) << "row " << row;
    EXPECT_TRUE(torch::allclose(fused.logvar[row], q.logvar[0], 1e-5, 1e-6)) << "row " << row;
  };
  expect_row(0, 0b010);  // first observation: q(z | {b})
  expect_row(1, 0b011);  // a_b on (dec_a(mu), x_b)
  expect_row(2, 0b111);  // a_b_c
  expect_row(3, 0b010);  // b again: q(z | {b}) of the new reading
  // And the union encoder differs from the unimodal one (the test could fail).
  auto only_b = vae->encode(0b010, {torch::Tensor(), x[1], torch::Tensor()});
  EXPECT_FALSE(torch::allclose(fused.mu[1], only_b.mu[1], 1e-3, 1e-3));
}

TEST(InPlaceFusion, RejectsMasksOutsideTheModalities) {
  torch_modules::M2VAE vae(small_options(2));
  torch::NoGradGuard no_grad;
  EXPECT_THROW(vae->fuse(torch::zeros({1, 2}), torch::tensor({0b100}, torch::kLong), 0, torch::zeros({1, 3})),
               c10::Error);
}

TEST(M2VAE, TrainingStepChangesWeightsAndEncodingDoesNot) {
  torch::manual_seed(6);
  torch_modules::M2VAE vae(small_options(2));
  auto x = random_batch(vae, 8, 4);
  auto before = vae->parameters()[0].clone();
  {
    torch::NoGradGuard g;
    vae->encode(0b11, x);
  }
  EXPECT_TRUE(torch::equal(before, vae->parameters()[0]));
  torch::optim::Adam opt(vae->parameters(), 1e-2);
  auto loss = vae->loss(x, at::make_generator<at::CPUGeneratorImpl>(1));
  opt.zero_grad();
  loss.total.backward();
  opt.step();
  EXPECT_FALSE(torch::equal(before, vae->parameters()[0]));
}

TEST(M2VAE, BadOptionsAreRejectedWithTheirName) {
  try {
    torch_modules::M2VAE vae(torch_modules::M2VAEOptions({{"a_b", 2}}));
    FAIL() << "no error";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("a_b"), std::string::npos);
  }
  EXPECT_THROW(torch_modules::M2VAE(torch_modules::M2VAEOptions({{"a", 0}})), c10::Error);
  EXPECT_THROW(torch_modules::M2VAE(torch_modules::M2VAEOptions({{"a", 2}, {"a", 2}})), c10::Error);
}
