// The class belief of the perceived environment fit for a pretrained M²VAE
// (docs/design.md#class-belief): one Gaussian naive Bayes per subset encoder, on that encoder's
// means of the pretraining (train) split; the joint one is also the evaluation's classifier.
#pragma once

#include "m2as/envs/perceived/class_belief.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace m2as::trainers {

/// Fits the belief on the train split of the data set that `checkpoint`'s config names.
envs::ClassBelief fit_class_belief(torch_modules::M2VAE& vae, const VaeCheckpoint& checkpoint);

}  // namespace m2as::trainers
