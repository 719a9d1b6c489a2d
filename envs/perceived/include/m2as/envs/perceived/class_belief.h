// The perceived environment's class belief of docs/design.md#class-belief: one Bayesian filter per PoI, the class
// prior updated by each observation's likelihood in turn; the class_kl reward is the KL of it after and before, and
// its expected gains are mutual informations under the filter's own predictive distribution.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "m2as/torch_modules/naive_bayes.h"

namespace m2as::envs {

/// The belief about a PoI's class, b(c) ∝ p(c) Π_t L_{m_t}(y_t | c): the class prior updated by
/// the likelihood of each observation, y the mean of the observing modality's single-modality
/// encoder q(z | {m}) (docs/design.md#class-belief). L_m is a Gaussian naive Bayes fitted on that
/// encoder's means of the pretraining data, made robust by a mixture with the reading's marginal,
/// L_m(y | c) = (1 − ε) N(y; μ_mc, σ²_mc) + ε p_m(y), so that one observation alone gives
/// (1 − ε) p(c | y) + ε p(c) and no reading can rule a class out. Products commute: the order of
/// the observations does not change the belief, and the expected gains of a whole sweep add up to
/// the mutual information I(C; readings) ≤ H(C) under the filter's own predictive distribution.
class ClassBelief {
 public:
  ClassBelief() = default;
  /// `by_modality[m]`: the class likelihood of modality m (its class prior is not used);
  /// `log_prior` [C]: log p(c) before any observation; `smoothing`: ε in [0, 1).
  ClassBelief(std::vector<torch_modules::GaussianNaiveBayes> by_modality, torch::Tensor log_prior,
              double smoothing = 0.01);
  bool defined() const { return log_prior_.defined(); }
  int64_t num_classes() const { return log_prior_.size(0); }
  int num_modalities() const { return static_cast<int>(by_modality_.size()); }
  /// D: the size of the readings y (the latent size).
  int64_t reading_dim() const { return by_modality_.front().means().size(1); }

  /// log L_m(y | c), double [R, C], for readings y [R, D] of modality m.
  torch::Tensor log_likelihood(int modality, const torch::Tensor& y) const;
  /// The filter's step: log b'(c) = log b(c) + log L_m(y | c) − log Σ_c' b(c') L_m(y | c'), for
  /// log beliefs [R, C] and readings y [R, D]; double [R, C].
  torch::Tensor update(const torch::Tensor& log_belief, int modality, const torch::Tensor& y) const;
  /// The expected information of one observation of modality m, double [R]: the mutual
  /// information I(C; Y_m) under belief b with c ~ b and y ~ L_m(· | c), Σ_c w_c E_{N_c}[KL(b'‖b)]
  /// with w = (1 − ε) b + ε p(c) (the mixture's part from p_m(y) moved onto the classes), each
  /// E_{N_c} the mean over y_cj = μ_mc + σ_mc ⊙ nodes_j. `nodes`: standard-normal points [S, D]
  /// shared by every row, or [R, S, D] one set per row.
  torch::Tensor expected_information(const torch::Tensor& log_belief, int modality, const torch::Tensor& nodes) const;

  /// The prior as R log beliefs, double [R, C].
  torch::Tensor prior(int64_t rows) const { return log_prior_.unsqueeze(0).expand({rows, num_classes()}).clone(); }
  /// KL(after ‖ before) per row, double [R]: the class information an observation added.
  static torch::Tensor information(const torch::Tensor& log_after, const torch::Tensor& log_before);

  const std::vector<torch_modules::GaussianNaiveBayes>& by_modality() const { return by_modality_; }
  const torch::Tensor& log_prior() const { return log_prior_; }
  double smoothing() const { return smoothing_; }

 private:
  /// log N(y; μ_mc, σ²_mc) for readings [..., D]: [..., C].
  torch::Tensor log_gaussians(int modality, const torch::Tensor& y) const;

  std::vector<torch_modules::GaussianNaiveBayes> by_modality_;
  torch::Tensor log_prior_;
  double smoothing_ = 0.01;
};

}  // namespace m2as::envs
