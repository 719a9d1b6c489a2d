// TorchScript export of a trained M²VAE (docs/design.md#interfaces): a torch::jit::Module built in C++ with the
// model's parameters registered and its methods defined in TorchScript source, so that
// torch::jit::load (C++) and torch.jit.load (Python) run it with the C++ module's outputs.
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <string>

#include "m2as/torch_modules/m2vae.h"

namespace m2as::trainers {

/// The TorchScript source of the methods: `encode_<subset>(member tensors in modality order)
/// -> (mu, logvar)` for every subset, `decode_<modality>(z) -> mean in [0, 1]`, and
/// `modality_names()`, `subset_names()`, `latent_dim()`.
std::string vae_script_source(const torch_modules::M2VAE& model);

/// The module (parameters copied, detached).
torch::jit::Module export_vae_module(const torch_modules::M2VAE& model);

/// Writes the module to `path` (atomically, core/atomic_file.h); m2as::Error if it cannot be written.
void export_vae(const torch_modules::M2VAE& model, const std::string& path);

/// `m2as export vae`: the M²VAE of a checkpoint of `m2as pretrain`, exported to `out`.
void run_export_vae(const std::string& checkpoint, const std::string& out);

}  // namespace m2as::trainers
