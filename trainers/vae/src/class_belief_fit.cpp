// Fitting the class belief of docs/design.md#class-belief on the pretraining data.
#include "m2as/trainers/vae/class_belief_fit.h"

#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain_config.h"
#include "m2as/trainers/vae/vae_evaluation.h"

namespace m2as::trainers {

envs::ClassBelief fit_class_belief(torch_modules::M2VAE& vae, const VaeCheckpoint& ck) {
  Config c = Config::parse(ck.config_yaml(), ck.path() + " (its config)");
  auto pc = read_pretrain_config(c);
  auto train = load_pretrain_data(pc.data).first;
  torch::NoGradGuard no_grad;
  auto x = model_inputs(vae, train);
  const auto& subsets = vae->subsets();
  std::vector<std::vector<torch::Tensor>> means(subsets.size());
  const int64_t N = train.size(), chunk = 4096;
  for (int64_t b = 0; b < N; b += chunk) {
    std::vector<torch::Tensor> xb;
    for (const auto& t : x) xb.push_back(t.slice(0, b, std::min(N, b + chunk)));
    auto q = vae->encode_all(xb);
    for (size_t i = 0; i < q.size(); ++i) means[i].push_back(q[i].mu);
  }
  const int64_t C = train.labels.max().item<int64_t>() + 1;
  std::vector<torch_modules::GaussianNaiveBayes> by(size_t{1} << vae->num_modalities());
  for (size_t i = 0; i < subsets.size(); ++i) by[subsets[i]].fit(torch::cat(means[i]), train.labels, C);
  auto log_prior = by.back().log_prior().clone();
  return envs::ClassBelief(std::move(by), log_prior);
}

}  // namespace m2as::trainers
