// Fitting the class belief of docs/design.md#class-belief on the pretraining data.
#include "m2as/trainers/vae/class_belief_fit.h"

#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain_config.h"
#include "m2as/trainers/vae/vae_evaluation.h"

namespace m2as::trainers {

FittedBelief fit_class_belief(torch_modules::M2VAE& vae, const VaeCheckpoint& ck) {
  Config c = Config::parse(ck.config_yaml(), ck.path() + " (its config)");
  auto pc = read_pretrain_config(c);
  auto train = load_pretrain_data(pc.data).first;
  torch::NoGradGuard no_grad;
  auto x = model_inputs(vae, train);
  const int64_t M = vae->num_modalities();
  // The single-modality encoders (one per modality, the filter's readings) and the joint one.
  std::vector<torch_modules::SubsetMask> masks;
  for (int64_t m = 0; m < M; ++m) masks.push_back(torch_modules::SubsetMask{1u << m});
  masks.push_back(torch_modules::SubsetMask{(1u << M) - 1});
  std::vector<std::vector<torch::Tensor>> means(masks.size());
  const int64_t N = train.size(), chunk = 4096;
  for (int64_t b = 0; b < N; b += chunk) {
    std::vector<torch::Tensor> xb;
    for (const auto& t : x) xb.push_back(t.slice(0, b, std::min(N, b + chunk)));
    for (size_t i = 0; i < masks.size(); ++i) means[i].push_back(vae->encode(masks[i], xb).mu);
  }
  const int64_t C = train.labels.max().item<int64_t>() + 1;
  std::vector<torch_modules::GaussianNaiveBayes> by(static_cast<size_t>(M));
  for (int64_t m = 0; m < M; ++m) by[m].fit(torch::cat(means[m]), train.labels, C);
  FittedBelief out;
  out.joint.fit(torch::cat(means.back()), train.labels, C);
  out.belief = envs::ClassBelief(std::move(by), out.joint.log_prior().clone());
  return out;
}

}  // namespace m2as::trainers
