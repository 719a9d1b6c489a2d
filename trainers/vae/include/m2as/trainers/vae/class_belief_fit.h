// The class belief of the perceived environment fit for a pretrained M²VAE
// (docs/design.md#class-belief): one Gaussian naive Bayes per modality on its single-modality encoder's
// means of the pretraining (train) split, and the joint encoder's, the evaluation's second classifier.
#pragma once

#include "m2as/envs/perceived/class_belief.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace m2as::trainers {

/// What fit_class_belief gives.
struct FittedBelief {
  envs::ClassBelief belief;                 ///< the class filter: per modality L_m(y | c), the class prior
  torch_modules::GaussianNaiveBayes joint;  ///< on the joint encoder q(z | all modalities)'s means
};

/// Fits both on the train split of the data set that `checkpoint`'s config names.
FittedBelief fit_class_belief(torch_modules::M2VAE& vae, const VaeCheckpoint& checkpoint);

}  // namespace m2as::trainers
