// Diagonal Gaussians in the latent space (docs/design.md#m2vae): closed-form KL, reparameterisation, and the
// fusion rules of the PoE / MoPoE alternatives. All functions are batched over the first dim.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace m2as::torch_modules {

/// q(z) = N(mu, diag exp(logvar)); mu and logvar are [B, D_z].
struct Gaussian {
  torch::Tensor mu;
  torch::Tensor logvar;
};

/// KL(N(mu_q, var_q) ‖ N(mu_p, var_p)) summed over the last dim: [B].
/// = ½ Σ ( logvar_p − logvar_q + (var_q + (mu_q − mu_p)²) / var_p − 1 ).
inline torch::Tensor kl_divergence(const Gaussian& q, const Gaussian& p) {
  auto var_ratio = (q.logvar - p.logvar).exp();
  auto mahalanobis = (q.mu - p.mu).pow(2) * (-p.logvar).exp();
  return 0.5 * (var_ratio + mahalanobis - 1.0 - (q.logvar - p.logvar)).sum(-1);
}

/// KL(q ‖ N(0, I)) summed over the last dim: [B].
inline torch::Tensor kl_to_standard_normal(const Gaussian& q) {
  return 0.5 * (q.logvar.exp() + q.mu.pow(2) - 1.0 - q.logvar).sum(-1);
}

/// Rows [offset, offset + B) of the noise drawn for `total` rows: a shard of a global batch then
/// draws what the whole batch would (data-parallel pretraining, docs/design.md#distributed).
/// total < 0: the noise of the B rows themselves.
struct NoiseRows {
  int64_t offset = 0;
  int64_t total = -1;
};

/// z = mu + exp(½ logvar) · ε, ε ~ N(0, I) drawn from `gen` (docs/design.md#m2vae: the standard form).
inline torch::Tensor reparameterize(const Gaussian& q, at::Generator gen, NoiseRows rows = {}) {
  torch::Tensor eps;
  if (rows.total < 0) {
    eps = at::randn(q.mu.sizes(), gen, q.mu.options());
  } else {
    TORCH_CHECK(rows.offset >= 0 && rows.offset + q.mu.size(0) <= rows.total, "reparameterize: rows [", rows.offset,
                ", ", rows.offset + q.mu.size(0), ") are not in a draw of ", rows.total);
    auto sizes = q.mu.sizes().vec();
    sizes[0] = rows.total;
    eps = at::randn(sizes, gen, q.mu.options()).narrow(0, rows.offset, q.mu.size(0));
  }
  return q.mu + (0.5 * q.logvar).exp() * eps;
}

/// Product of Gaussian experts (MVAE): precisions add, means are precision-weighted. With
/// `with_prior` the prior expert N(0, I) takes part, as in Wu & Goodman's MVAE.
inline Gaussian product_of_experts(const std::vector<Gaussian>& experts, bool with_prior = true) {
  TORCH_CHECK(!experts.empty(), "product_of_experts: no experts");
  auto precision = (-experts[0].logvar).exp();
  auto weighted_mu = experts[0].mu * precision;
  for (size_t i = 1; i < experts.size(); ++i) {
    auto p = (-experts[i].logvar).exp();
    precision = precision + p;
    weighted_mu = weighted_mu + experts[i].mu * p;
  }
  if (with_prior) precision = precision + 1.0;
  return {weighted_mu / precision, -precision.log()};
}

/// The Gaussian with the first two moments of the uniform mixture of `components` (how MoPoE's
/// mixture posterior is summarised as one (mu, logvar) pair for in-place fusion and export).
inline Gaussian moment_matched_mixture(const std::vector<Gaussian>& components) {
  TORCH_CHECK(!components.empty(), "moment_matched_mixture: no components");
  const double k = static_cast<double>(components.size());
  auto mean = components[0].mu / k;
  auto second = (components[0].logvar.exp() + components[0].mu.pow(2)) / k;
  for (size_t i = 1; i < components.size(); ++i) {
    mean = mean + components[i].mu / k;
    second = second + (components[i].logvar.exp() + components[i].mu.pow(2)) / k;
  }
  return {mean, (second - mean.pow(2)).clamp_min(1e-12).log()};
}

}  // namespace m2as::torch_modules
