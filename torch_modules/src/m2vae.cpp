// M²VAE of docs/design.md#m2vae: construction, encoders, decoders, the weighted bound with mutual terms and
// re-encoding, and in-place fusion.
#include "m2as/torch_modules/m2vae.h"

#include "m2as/torch_modules/mlp.h"

#include <cctype>
#include <set>

namespace m2as {
template <>
const EnumNames<torch_modules::Likelihood>& enum_names<torch_modules::Likelihood>() {
  static const EnumNames<torch_modules::Likelihood> n{{torch_modules::Likelihood::kBernoulli, "bernoulli"},
                                                      {torch_modules::Likelihood::kGaussian, "gaussian"}};
  return n;
}
template <>
const EnumNames<torch_modules::Fusion>& enum_names<torch_modules::Fusion>() {
  static const EnumNames<torch_modules::Fusion> n{{torch_modules::Fusion::kSubsetEncoders, "m2vae"},
                                                  {torch_modules::Fusion::kPoE, "poe"},
                                                  {torch_modules::Fusion::kMoPoE, "mopoe"}};
  return n;
}
template <>
const EnumNames<torch_modules::Weighting>& enum_names<torch_modules::Weighting>() {
  static const EnumNames<torch_modules::Weighting> n{{torch_modules::Weighting::kDerived, "derived"},
                                                     {torch_modules::Weighting::kUniform, "uniform"}};
  return n;
}
}  // namespace m2as

namespace m2as::torch_modules {

namespace {

void check_options(const M2VAEOptions& o) {
  const auto& mods = o.modalities();
  TORCH_CHECK(!mods.empty(), "M2VAE: at least one modality is needed");
  TORCH_CHECK(mods.size() <= 8, "M2VAE: at most 8 modalities (2^M - 1 encoders), got ", mods.size());
  std::set<std::string> seen;
  for (const auto& m : mods) {
    TORCH_CHECK(!m.name.empty(), "M2VAE: a modality has an empty name");
    for (char c : m.name)
      TORCH_CHECK(std::isalnum(static_cast<unsigned char>(c)), "M2VAE: modality name '", m.name,
                  "' may hold letters and digits only (subset names join them with '_')");
    TORCH_CHECK(seen.insert(m.name).second, "M2VAE: modality '", m.name, "' is given twice");
    TORCH_CHECK(m.size > 0, "M2VAE: modality '", m.name, "' has size ", m.size);
  }
  TORCH_CHECK(o.latent_dim() > 0, "M2VAE: latent_dim must be positive");
  TORCH_CHECK(!o.trunk_hidden().empty(), "M2VAE: trunk_hidden needs at least one layer");
  for (auto v : {o.trunk_hidden(), o.fusion_hidden(), o.decoder_hidden()})
    for (int64_t h : v) TORCH_CHECK(h > 0, "M2VAE: hidden sizes must be positive, got ", h);
  TORCH_CHECK(o.alpha() >= 0 && o.beta_norm() >= 0 && o.reencode_weight() >= 0,
              "M2VAE: alpha, beta_norm and reencode_weight must be >= 0");
}

}  // namespace

M2VAEImpl::M2VAEImpl(M2VAEOptions options) : options_(std::move(options)) {
  check_options(options_);
  const auto& mods = options_.modalities();
  const int64_t M = num_modalities();
  for (const auto& m : mods) names_.push_back(m.name);
  subsets_ = enumerate_subsets(static_cast<int>(M));
  for (SubsetMask s : subsets_) subset_names_.push_back(torch_modules::subset_name(s, names_));

  const int64_t feat = options_.trunk_hidden().back();
  for (int64_t m = 0; m < M; ++m)
    trunks_.push_back(register_module("trunk_" + names_[m], make_mlp(mods[m].size, options_.trunk_hidden(), 0)));
  for (size_t i = 0; i < subsets_.size(); ++i) {
    if (!has_head(subsets_[i])) {
      heads_.emplace_back(torch::nn::ModuleList());
      continue;
    }
    const int64_t in = feat * subset_size(subsets_[i]);
    heads_.push_back(
        register_module("head_" + subset_names_[i], make_mlp(in, options_.fusion_hidden(), 2 * options_.latent_dim())));
  }
  for (int64_t m = 0; m < M; ++m)
    decoders_.push_back(register_module("decoder_" + names_[m],
                                        make_mlp(options_.latent_dim(), options_.decoder_hidden(), mods[m].size)));
}

bool M2VAEImpl::has_head(SubsetMask s) const {
  return options_.fusion() == Fusion::kSubsetEncoders || subset_size(s) == 1;
}

std::string M2VAEImpl::subset_name(SubsetMask s) const { return subset_names_[subset_index(s)]; }

int64_t M2VAEImpl::subset_index(SubsetMask s) const {
  for (size_t i = 0; i < subsets_.size(); ++i)
    if (subsets_[i] == s) return static_cast<int64_t>(i);
  TORCH_CHECK(false, "M2VAE: no subset with mask ", s, " among ", num_modalities(), " modalities");
}

double M2VAEImpl::beta(SubsetMask s) const {
  int64_t d = 0;
  for (int m : subset_members(s)) d += options_.modalities()[m].size;
  return options_.beta_norm() * static_cast<double>(d) / static_cast<double>(options_.latent_dim());
}

torch::Tensor M2VAEImpl::trunk_features(int64_t m, const torch::Tensor& x) {
  TORCH_CHECK(x.defined() && x.dim() == 2 && x.size(1) == options_.modalities()[m].size, "M2VAE: input of modality '",
              names_[m], "' must be [B, ", options_.modalities()[m].size, "], got ",
              x.defined() ? x.sizes() : c10::IntArrayRef{});
  return mlp_forward(trunks_[m], x, /*activate_last=*/true);
}

Gaussian M2VAEImpl::head_forward(int64_t subset_idx, const std::vector<torch::Tensor>& features) {
  std::vector<torch::Tensor> parts;
  for (int m : subset_members(subsets_[subset_idx])) parts.push_back(features[m]);
  auto out = mlp_forward(heads_[subset_idx], torch::cat(parts, 1), /*activate_last=*/false);
  auto chunks = out.chunk(2, 1);
  return {chunks[0], chunks[1]};
}

// The component q(z | S) the bound is taken over: the subset's own head (M²VAE) or the product
// of S's unimodal experts with the prior (PoE, and MoPoE's mixture components).
static Gaussian component(M2VAEImpl& vae, SubsetMask s, const std::vector<Gaussian>& experts,
                          const std::function<Gaussian(int64_t)>& head) {
  if (vae.options().fusion() == Fusion::kSubsetEncoders) return head(vae.subset_index(s));
  std::vector<Gaussian> members;
  for (int m : subset_members(s)) members.push_back(experts[m]);
  return product_of_experts(members, /*with_prior=*/true);
}

Gaussian M2VAEImpl::posterior(SubsetMask s, const std::vector<torch::Tensor>& features) {
  const auto head = [&](int64_t idx) { return head_forward(idx, features); };
  if (options_.fusion() == Fusion::kSubsetEncoders) return head(subset_index(s));
  std::vector<Gaussian> experts(num_modalities());
  for (int m : subset_members(s)) experts[m] = head(subset_index(1u << m));
  if (options_.fusion() == Fusion::kPoE) return component(*this, s, experts, head);
  std::vector<Gaussian> mixture;  // MoPoE: every non-empty T ⊆ S
  for (SubsetMask t : subsets_)
    if ((t & s) == t) mixture.push_back(component(*this, t, experts, head));
  return moment_matched_mixture(mixture);
}

Gaussian M2VAEImpl::encode(SubsetMask subset, const std::vector<torch::Tensor>& x) {
  subset_index(subset);  // validates the mask
  TORCH_CHECK(static_cast<int64_t>(x.size()) == num_modalities(), "M2VAE::encode: expected ", num_modalities(),
              " input slots, got ", x.size());
  std::vector<torch::Tensor> features(num_modalities());
  for (int m : subset_members(subset)) features[m] = trunk_features(m, x[m]);
  return posterior(subset, features);
}

std::vector<Gaussian> M2VAEImpl::encode_all(const std::vector<torch::Tensor>& x) {
  TORCH_CHECK(static_cast<int64_t>(x.size()) == num_modalities(), "M2VAE::encode_all: expected ", num_modalities(),
              " inputs, got ", x.size());
  std::vector<torch::Tensor> features;
  for (int64_t m = 0; m < num_modalities(); ++m) features.push_back(trunk_features(m, x[m]));
  std::vector<Gaussian> out;
  for (SubsetMask s : subsets_) out.push_back(posterior(s, features));
  return out;
}

torch::Tensor M2VAEImpl::decode_logits(int64_t modality, const torch::Tensor& z) {
  TORCH_CHECK(modality >= 0 && modality < num_modalities(), "M2VAE: no modality ", modality);
  return mlp_forward(decoders_[modality], z, /*activate_last=*/false);
}

torch::Tensor M2VAEImpl::decode(int64_t modality, const torch::Tensor& z) {
  return torch::sigmoid(decode_logits(modality, z));
}

torch::Tensor M2VAEImpl::reconstruction_loss(int64_t modality, const torch::Tensor& logits,
                                             const torch::Tensor& target) const {
  if (options_.modalities()[modality].likelihood == Likelihood::kBernoulli)
    return torch::binary_cross_entropy_with_logits(logits, target, {}, {}, at::Reduction::None).sum(1);
  return (torch::sigmoid(logits) - target).pow(2).sum(1);
}

M2VAELoss M2VAEImpl::loss(const std::vector<torch::Tensor>& x, at::Generator gen, NoiseRows noise) {
  const int64_t M = num_modalities();
  TORCH_CHECK(static_cast<int64_t>(x.size()) == M, "M2VAE::loss: expected ", M, " inputs, got ", x.size());
  const int64_t B = x[0].size(0);
  const bool mopoe = options_.fusion() == Fusion::kMoPoE;
  const size_t P = subsets_.size();

  std::vector<torch::Tensor> features;
  for (int64_t m = 0; m < M; ++m) features.push_back(trunk_features(m, x[m]));
  const auto head = [&](int64_t idx) { return head_forward(idx, features); };
  std::vector<Gaussian> experts(M);
  if (options_.fusion() != Fusion::kSubsetEncoders)
    for (int64_t m = 0; m < M; ++m) experts[m] = head(subset_index(1u << m));
  std::vector<Gaussian> q;
  std::vector<torch::Tensor> z;
  for (SubsetMask s : subsets_) {
    q.push_back(component(*this, s, experts, head));
    z.push_back(reparameterize(q.back(), gen, noise));
  }

  // Which subsets decode which modality: members (M²VAE, PoE) or all (MoPoE). One decoder call
  // per modality on the stacked z of all those subsets.
  const SubsetMask all = (1u << M) - 1;
  std::vector<torch::Tensor> recon(P);
  std::vector<std::vector<torch::Tensor>> recon_mean(P, std::vector<torch::Tensor>(M));
  for (int64_t m = 0; m < M; ++m) {
    std::vector<size_t> users;
    std::vector<torch::Tensor> zs;
    for (size_t i = 0; i < P; ++i)
      if (((mopoe ? all : subsets_[i]) >> m) & 1u) {
        users.push_back(i);
        zs.push_back(z[i]);
      }
    auto logits = decode_logits(m, torch::cat(zs, 0)).split(B, 0);
    for (size_t j = 0; j < users.size(); ++j) {
      auto r = reconstruction_loss(m, logits[j], x[m]);
      recon[users[j]] = recon[users[j]].defined() ? recon[users[j]] + r : r;
      recon_mean[users[j]][m] = torch::sigmoid(logits[j]);
    }
  }

  M2VAELoss out;
  auto total = torch::zeros({}, x[0].options());
  std::vector<torch::Tensor> block(P);
  for (size_t i = 0; i < P; ++i) {
    const SubsetMask s = subsets_[i];
    auto kl = kl_to_standard_normal(q[i]);
    const double beta_s = beta(mopoe ? all : s);
    auto elbo = -recon[i] - beta_s * kl;
    out.terms["recon/" + subset_names_[i]] = recon[i].mean();
    out.terms["kl/" + subset_names_[i]] = kl.mean();
    out.terms["elbo/" + subset_names_[i]] = elbo.mean();
    block[i] = -elbo;
  }
  for (const auto& [b, a] : mutual_pairs(static_cast<int>(M))) {
    const int64_t ib = subset_index(b), ia = subset_index(a);
    auto mutual = kl_divergence(q[ib], q[ia]);
    out.terms["mutual/" + subset_names_[ib] + "|" + subset_names_[ia]] = mutual.mean();
    block[ib] = block[ib] + options_.alpha() * mutual;
  }
  if (options_.reencode_weight() > 0) {
    // Re-encode the decoded members of S with S's own encoder (trunks batched across subsets).
    std::vector<std::vector<torch::Tensor>> feat_hat(P, std::vector<torch::Tensor>(M));
    for (int64_t m = 0; m < M; ++m) {
      std::vector<size_t> users;
      std::vector<torch::Tensor> xs;
      for (size_t i = 0; i < P; ++i)
        if ((subsets_[i] >> m) & 1u) {
          users.push_back(i);
          xs.push_back(recon_mean[i][m]);
        }
      auto f = trunk_features(m, torch::cat(xs, 0)).split(B, 0);
      for (size_t j = 0; j < users.size(); ++j) feat_hat[users[j]][m] = f[j];
    }
    for (size_t i = 0; i < P; ++i) {
      const auto head_hat = [&](int64_t idx) { return head_forward(idx, feat_hat[i]); };
      std::vector<Gaussian> experts_hat(M);
      if (options_.fusion() != Fusion::kSubsetEncoders)
        for (int m : subset_members(subsets_[i])) experts_hat[m] = head_hat(subset_index(1u << m));
      auto q_hat = component(*this, subsets_[i], experts_hat, head_hat);
      auto re = kl_divergence(q[i], q_hat);
      out.terms["reencode/" + subset_names_[i]] = re.mean();
      block[i] = block[i] + options_.reencode_weight() * re;
    }
  }
  for (size_t i = 0; i < P; ++i) {
    const double w =
        mopoe ? 1.0 / static_cast<double>(P) : subset_weight(subsets_[i], static_cast<int>(M), options_.weighting());
    total = total + w * block[i].mean();
  }
  out.total = total;
  return out;
}

torch::Tensor M2VAEImpl::elbo_all_modalities(SubsetMask subset, const std::vector<torch::Tensor>& x,
                                             at::Generator gen) {
  auto q = encode(subset, x);
  auto z = reparameterize(q, gen);
  auto elbo = -kl_to_standard_normal(q);
  for (int64_t m = 0; m < num_modalities(); ++m) elbo = elbo - reconstruction_loss(m, decode_logits(m, z), x[m]);
  return elbo;
}

Gaussian M2VAEImpl::fuse(const torch::Tensor& mu, const torch::Tensor& seen, int64_t modality,
                         const torch::Tensor& x_m) {
  const int64_t M = num_modalities();
  TORCH_CHECK(modality >= 0 && modality < M, "M2VAE::fuse: no modality ", modality);
  TORCH_CHECK(mu.dim() == 2 && seen.dim() == 1 && seen.size(0) == mu.size(0) && x_m.size(0) == mu.size(0),
              "M2VAE::fuse: mu [B, D_z], seen [B] and x_m [B, D_m] must share B");
  auto unions = (seen.to(torch::kLong) | (int64_t{1} << modality)).to(torch::kCPU);
  TORCH_CHECK(unions.lt(int64_t{1} << M).all().item<bool>() && seen.ge(0).all().item<bool>(),
              "M2VAE::fuse: seen masks must only hold bits of the ", M, " modalities");
  // Decode what was seen (every other modality that some row saw, for all rows: decoding only
  // those rows would change the GEMM shapes and with them the last bits), add the observation.
  const auto masks = unions.contiguous();
  const int64_t* u = masks.data_ptr<int64_t>();
  int64_t seen_by_some_row = 0;
  for (int64_t b = 0; b < masks.numel(); ++b) seen_by_some_row |= u[b];
  std::vector<torch::Tensor> inputs(M);
  for (int64_t v = 0; v < M; ++v)
    if (v == modality)
      inputs[v] = x_m;
    else if ((seen_by_some_row >> v) & 1)
      inputs[v] = decode(v, mu);
  // Each modality's trunk runs once on all rows; each union subset's head on its own rows.
  std::vector<torch::Tensor> features(M);
  for (int64_t v = 0; v < M; ++v)
    if (inputs[v].defined()) features[v] = trunk_features(v, inputs[v]);
  auto out_mu = torch::empty_like(mu), out_logvar = torch::empty_like(mu);
  for (SubsetMask s : subsets_) {
    if (!((s >> modality) & 1u)) continue;
    auto rows = (unions == static_cast<int64_t>(s)).nonzero().flatten().to(mu.device());
    if (rows.numel() == 0) continue;
    std::vector<torch::Tensor> fs(M);
    for (int m : subset_members(s)) fs[m] = features[m].index_select(0, rows);
    auto q = posterior(s, fs);
    out_mu = out_mu.index_copy(0, rows, q.mu);
    out_logvar = out_logvar.index_copy(0, rows, q.logvar);
  }
  return {out_mu, out_logvar};
}

}  // namespace m2as::torch_modules
