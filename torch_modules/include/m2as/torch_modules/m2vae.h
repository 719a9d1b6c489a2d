// The multi-modal variational autoencoder M²VAE of docs/design.md#m2vae (Korthals et al., FUSION 2019):
// shared per-modality trunks, one Gaussian encoder head per non-empty subset of modalities,
// shared decoders, prior N(0, I), the weighted subset-ELBO + α mutual-KL bound, optional
// re-encoding loss, and in-place fusion. PoE (MVAE) and MoPoE fusion are offered behind the
// same interface for comparisons.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "m2as/core/enum_names.h"
#include "m2as/torch_modules/gaussian.h"
#include "m2as/torch_modules/subsets.h"

namespace m2as::torch_modules {

/// Reconstruction likelihood of a modality: Bernoulli (binary cross-entropy) or Gaussian
/// (squared error summed over elements).
enum class Likelihood { kBernoulli, kGaussian };

/// How subset posteriors q(z | S) are formed.
enum class Fusion {
  /// The M²VAE: a separate inference head for every subset (not a product of experts).
  kSubsetEncoders,
  /// Product of the unimodal Gaussian experts and the prior (MVAE, Wu & Goodman 2018).
  kPoE,
  /// Mixture of the products of experts of all subsets of S (MoPoE, Sutter et al. 2021);
  /// encode() returns its moment-matched Gaussian.
  kMoPoE,
};

/// One sensing modality: its name (letters and digits only, it is joined with `_` into subset
/// names), input size D_m and likelihood.
struct ModalitySpec {
  std::string name;
  int64_t size = 0;
  Likelihood likelihood = Likelihood::kGaussian;
};

/// Options of M2VAE. Example (the paper's `mog` model):
/// `M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({128}).decoder_hidden({128})`.
struct M2VAEOptions {
  /* implicit */ M2VAEOptions(std::vector<ModalitySpec> modalities) : modalities_(std::move(modalities)) {}
  /// The modalities, in the configuration's order (this order names subsets).
  TORCH_ARG(std::vector<ModalitySpec>, modalities);
  /// Latent size D_z (2 in the papers: it makes the latent space drawable).
  TORCH_ARG(int64_t, latent_dim) = 2;
  /// Hidden sizes of each per-modality trunk D_m → … (ReLU after every layer).
  TORCH_ARG(std::vector<int64_t>, trunk_hidden) = std::vector<int64_t>{256, 128};
  /// Hidden sizes of each subset's fusion head on the concatenated trunk outputs.
  TORCH_ARG(std::vector<int64_t>, fusion_hidden) = std::vector<int64_t>{64};
  /// Hidden sizes of each decoder D_z → … → D_m (sigmoid output).
  TORCH_ARG(std::vector<int64_t>, decoder_hidden) = std::vector<int64_t>{128, 256};
  /// Subset encoders (the M²VAE), PoE or MoPoE.
  TORCH_ARG(Fusion, fusion) = Fusion::kSubsetEncoders;
  /// Weights w_S of the subset blocks in the bound.
  TORCH_ARG(Weighting, weighting) = Weighting::kDerived;
  /// α of the mutual terms α · KL(q(z|B) ‖ q(z|A)) (α = 1 collapses the classes).
  TORCH_ARG(double, alpha) = 0.01;
  /// β_norm: β_S = β_norm · (Σ_{m∈S} D_m) / D_z.
  TORCH_ARG(double, beta_norm) = 0.01;
  /// λ_re of the re-encoding loss KL(q(z|S, x) ‖ q(z|S, x̂)); 0 switches it off.
  TORCH_ARG(double, reencode_weight) = 0.0;
};

/// The loss of docs/design.md#m2vae (to minimise) and every term by name, for logging and tests:
/// `elbo/S` (with β_S), `recon/S`, `kl/S` (to the prior), `mutual/B|A`, `reencode/S`; each a
/// batch mean. For MoPoE `recon/S` covers all modalities decoded from q(z | S).
struct M2VAELoss {
  torch::Tensor total;
  std::map<std::string, torch::Tensor> terms;
};

class M2VAEImpl : public torch::nn::Module {
 public:
  explicit M2VAEImpl(M2VAEOptions options);

  /// q(z | S). `x` holds one tensor per modality in option order, [B, D_m]; entries of
  /// modalities outside `subset` are ignored and may be undefined.
  Gaussian encode(SubsetMask subset, const std::vector<torch::Tensor>& x);
  /// q(z | S) for every subset of `subsets()` at once, sharing the trunk passes.
  std::vector<Gaussian> encode_all(const std::vector<torch::Tensor>& x);
  /// Decoder logits of modality m for z [B, D_z].
  torch::Tensor decode_logits(int64_t modality, const torch::Tensor& z);
  /// Decoder mean (sigmoid of the logits) of modality m, in [0, 1].
  torch::Tensor decode(int64_t modality, const torch::Tensor& z);

  /// Per-sample reconstruction loss of modality m (BCE or squared error, summed over
  /// elements): [B].
  torch::Tensor reconstruction_loss(int64_t modality, const torch::Tensor& logits, const torch::Tensor& target) const;

  /// The training loss of docs/design.md#m2vae on a batch with every modality present. `noise`
  /// places the batch in a larger one whose reparameterisation noise it shares (NoiseRows).
  M2VAELoss loss(const std::vector<torch::Tensor>& x, at::Generator gen, NoiseRows noise = {});

  /// Per-sample ELBO (β = 1) of q(z | S) decoding *all* modalities, one z sample: [B]
  /// (what the summary reports as the test ELBO of S).
  torch::Tensor elbo_all_modalities(SubsetMask subset, const std::vector<torch::Tensor>& x, at::Generator gen);

  /// In-place fusion (docs/design.md#m2vae). A batch of PoIs with embedding means `mu` [B, D_z] and the
  /// modalities that have seen them as bit masks `seen` (int64 [B], 0 = none) is observed by
  /// modality m with `x_m` [B, D_m]: decode x̂_v = dec_v(mu) for v ∈ V, encode (x̂_V, x_m) with
  /// the encoder of V ∪ {m}. Rows with V = ∅ get q(z | {m}).
  Gaussian fuse(const torch::Tensor& mu, const torch::Tensor& seen, int64_t modality, const torch::Tensor& x_m);

  const M2VAEOptions& options() const { return options_; }
  int64_t num_modalities() const { return static_cast<int64_t>(options_.modalities().size()); }
  const std::vector<std::string>& modality_names() const { return names_; }
  /// Subsets in enumerate_subsets order; `subset_names()[i]` names `subsets()[i]`.
  const std::vector<SubsetMask>& subsets() const { return subsets_; }
  const std::vector<std::string>& subset_names() const { return subset_names_; }
  std::string subset_name(SubsetMask s) const;
  /// Index of `s` in subsets(); throws for an empty or out-of-range mask.
  int64_t subset_index(SubsetMask s) const;
  /// β_S of docs/design.md#m2vae.
  double beta(SubsetMask s) const;
  /// Whether q(z | S) has its own head (kSubsetEncoders: every S; PoE / MoPoE: singletons).
  bool has_head(SubsetMask s) const;

  /// Layer access for the TorchScript export: trunk m, head of subset index i, decoder m.
  torch::nn::ModuleList trunk(int64_t m) const { return trunks_[m]; }
  torch::nn::ModuleList head(int64_t subset_idx) const { return heads_[subset_idx]; }
  torch::nn::ModuleList decoder(int64_t m) const { return decoders_[m]; }

 private:
  torch::Tensor trunk_features(int64_t m, const torch::Tensor& x);
  Gaussian head_forward(int64_t subset_idx, const std::vector<torch::Tensor>& features);
  /// q(z | S) from trunk features (one per modality, members defined).
  Gaussian posterior(SubsetMask s, const std::vector<torch::Tensor>& features);

  M2VAEOptions options_;
  std::vector<std::string> names_;
  std::vector<SubsetMask> subsets_;
  std::vector<std::string> subset_names_;
  std::vector<torch::nn::ModuleList> trunks_;
  std::vector<torch::nn::ModuleList> heads_;  // by subset index; empty list when no head
  std::vector<torch::nn::ModuleList> decoders_;
};

TORCH_MODULE(M2VAE);

}  // namespace m2as::torch_modules

namespace m2as {
/// bernoulli, gaussian.
template <>
const EnumNames<torch_modules::Likelihood>& enum_names<torch_modules::Likelihood>();
/// m2vae (subset encoders), poe, mopoe.
template <>
const EnumNames<torch_modules::Fusion>& enum_names<torch_modules::Fusion>();
/// derived, uniform.
template <>
const EnumNames<torch_modules::Weighting>& enum_names<torch_modules::Weighting>();
}  // namespace m2as
