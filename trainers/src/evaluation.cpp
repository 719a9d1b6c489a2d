// M²VAE evaluation of SPEC §2: test ELBOs, latent coherence, cross-modal reconstruction.
#include "m2as/trainers/evaluation.h"

#include <fmt/format.h>

#include "m2as/error.h"

namespace m2as::trainers {

void GaussianNaiveBayes::fit(const torch::Tensor& X, const torch::Tensor& y, int64_t num_classes) {
  TORCH_CHECK(X.dim() == 2 && y.dim() == 1 && X.size(0) == y.size(0), "GaussianNaiveBayes: X [N, D], y [N]");
  auto Xd = X.to(torch::kDouble);
  const int64_t D = X.size(1);
  means_ = torch::zeros({num_classes, D}, torch::kDouble);
  vars_ = torch::ones({num_classes, D}, torch::kDouble);
  log_prior_ = torch::full({num_classes}, -std::numeric_limits<double>::infinity(), torch::kDouble);
  const double eps = var_smoothing_ * Xd.var(0, /*unbiased=*/false).max().item<double>();
  for (int64_t c = 0; c < num_classes; ++c) {
    auto rows = Xd.index({y == c});
    if (rows.size(0) == 0) continue;
    means_[c] = rows.mean(0);
    vars_[c] = rows.var(0, /*unbiased=*/false) + eps;
    log_prior_[c] = std::log(static_cast<double>(rows.size(0)) / static_cast<double>(X.size(0)));
  }
  vars_ = vars_.clamp_min(std::max(eps, 1e-300));
}

void GaussianNaiveBayes::set_state(torch::Tensor means, torch::Tensor variances, torch::Tensor log_prior) {
  TORCH_CHECK(means.dim() == 2 && variances.sizes() == means.sizes() && log_prior.dim() == 1 &&
                  log_prior.size(0) == means.size(0),
              "GaussianNaiveBayes: state must be means [C, D], variances [C, D], log_prior [C]");
  means_ = means.to(torch::kDouble);
  vars_ = variances.to(torch::kDouble);
  log_prior_ = log_prior.to(torch::kDouble);
}

torch::Tensor GaussianNaiveBayes::joint_log_likelihood(const torch::Tensor& X) const {
  TORCH_CHECK(means_.defined(), "GaussianNaiveBayes: fit first");
  auto Xd = X.to(torch::kDouble).unsqueeze(1);  // [N, 1, D]
  auto ll = -0.5 * ((Xd - means_).pow(2) / vars_ + vars_.log() + std::log(2 * M_PI)).sum(2);
  return ll + log_prior_;
}

torch::Tensor GaussianNaiveBayes::predict_proba(const torch::Tensor& X) const {
  return torch::softmax(joint_log_likelihood(X), 1);
}

torch::Tensor GaussianNaiveBayes::predict(const torch::Tensor& X) const {
  return joint_log_likelihood(X).argmax(1);
}

double GaussianNaiveBayes::accuracy(const torch::Tensor& X, const torch::Tensor& y) const {
  return predict(X).eq(y).to(torch::kDouble).mean().item<double>();
}

std::vector<torch::Tensor> model_inputs(const M2VAE& model, const data::Dataset& ds) {
  std::vector<torch::Tensor> x;
  for (const auto& name : model->modality_names()) {
    auto it = ds.inputs.find(name);
    if (it == ds.inputs.end())
      throw Error(fmt::format("data set has no modality '{}' that the model needs", name));
    x.push_back(it->second);
  }
  return x;
}

namespace {

std::vector<torch::Tensor> slice_rows(const std::vector<torch::Tensor>& x, int64_t begin, int64_t end) {
  std::vector<torch::Tensor> out;
  for (const auto& t : x) out.push_back(t.slice(0, begin, end));
  return out;
}

// Means of every subset encoder for all rows of x, batched.
std::vector<torch::Tensor> all_means(M2VAE& model, const std::vector<torch::Tensor>& x) {
  const int64_t N = x[0].size(0), chunk = 4096;
  std::vector<std::vector<torch::Tensor>> parts(model->subsets().size());
  for (int64_t b = 0; b < N; b += chunk) {
    auto q = model->encode_all(slice_rows(x, b, std::min(N, b + chunk)));
    for (size_t i = 0; i < q.size(); ++i) parts[i].push_back(q[i].mu);
  }
  std::vector<torch::Tensor> out;
  for (auto& p : parts) out.push_back(torch::cat(p, 0));
  return out;
}

}  // namespace

VaeEvaluation evaluate_vae(M2VAE& model, const data::Dataset& train, const data::Dataset& test,
                           int64_t elbo_samples, uint64_t seed) {
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  VaeEvaluation ev;
  const auto x_train = model_inputs(model, train), x_test = model_inputs(model, test);
  const auto& names = model->subset_names();
  const int64_t joint = static_cast<int64_t>(names.size()) - 1;  // the last subset holds all

  const auto train_means = all_means(model, x_train);
  const auto test_means = all_means(model, x_test);
  const int64_t num_classes =
      std::max(train.labels.max().item<int64_t>(), test.labels.max().item<int64_t>()) + 1;
  GaussianNaiveBayes gnb;
  gnb.fit(train_means[joint], train.labels, num_classes);

  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const int64_t N = test.size(), chunk = 4096;
  for (size_t i = 0; i < names.size(); ++i) {
    const SubsetMask s = model->subsets()[i];
    ev.test_means[names[i]] = test_means[i];
    ev.coherence[names[i]] = gnb.accuracy(test_means[i], test.labels);
    double elbo = 0;
    for (int64_t k = 0; k < elbo_samples; ++k)
      for (int64_t b = 0; b < N; b += chunk)
        elbo += model->elbo_all_modalities(s, slice_rows(x_test, b, std::min(N, b + chunk)), gen)
                    .sum()
                    .item<double>();
    ev.test_elbo[names[i]] = elbo / static_cast<double>(N * elbo_samples);
    for (int64_t m = 0; m < model->num_modalities(); ++m) {
      if ((s >> m) & 1u) continue;
      auto rec = model->decode(m, test_means[i]);
      ev.cross_reconstruction_mse[names[i]][model->modality_names()[m]] =
          (rec - x_test[m]).pow(2).mean().item<double>();
    }
  }
  model->train(was_training);
  return ev;
}

}  // namespace m2as::trainers
