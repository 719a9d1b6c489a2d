// M²VAE evaluation of docs/design.md#m2vae: test ELBOs, latent coherence, cross-modal reconstruction.
#include "m2as/trainers/vae/vae_evaluation.h"

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::trainers {

std::vector<torch::Tensor> model_inputs(const torch_modules::M2VAE& model, const data::Dataset& ds) {
  std::vector<torch::Tensor> x;
  for (const auto& name : model->modality_names()) {
    auto it = ds.inputs.find(name);
    if (it == ds.inputs.end()) throw Error(fmt::format("data set has no modality '{}' that the model needs", name));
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
std::vector<torch::Tensor> all_means(torch_modules::M2VAE& model, const std::vector<torch::Tensor>& x) {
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

VaeEvaluation evaluate_vae(torch_modules::M2VAE& model, const data::Dataset& train, const data::Dataset& test,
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
  const int64_t num_classes = std::max(train.labels.max().item<int64_t>(), test.labels.max().item<int64_t>()) + 1;
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(train_means[joint], train.labels, num_classes);

  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const int64_t N = test.size(), chunk = 4096;
  for (size_t i = 0; i < names.size(); ++i) {
    const torch_modules::SubsetMask s = model->subsets()[i];
    ev.test_means[names[i]] = test_means[i];
    ev.coherence[names[i]] = gnb.accuracy(test_means[i], test.labels);
    double elbo = 0;
    for (int64_t k = 0; k < elbo_samples; ++k)
      for (int64_t b = 0; b < N; b += chunk)
        elbo += model->elbo_all_modalities(s, slice_rows(x_test, b, std::min(N, b + chunk)), gen).sum().item<double>();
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
