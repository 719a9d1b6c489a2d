// What an M²VAE checkpoint holds, in one place: the model options (so the model can be rebuilt
// without its config), its weights, the optimizer state, the RNG state, the epoch and the
// resolved config. Written to a temporary file and renamed, so a good checkpoint is never
// replaced by half a file.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>

#include "m2as/torch_modules/m2vae.h"

namespace m2as::trainers {

/// The model options as YAML text (modalities with size and likelihood, sizes, fusion, weights).
std::string vae_options_to_yaml(const torch_modules::M2VAEOptions& options);
/// Inverse of vae_options_to_yaml; m2as::Error naming `where` for missing or bad fields.
torch_modules::M2VAEOptions vae_options_from_yaml(const std::string& yaml, const std::string& where);

/// Writes model, optimizer, generator state, epoch and config to `path` (atomically, core/atomic_file.h).
void save_vae_checkpoint(const std::string& path, torch_modules::M2VAE& model, torch::optim::Optimizer& optimizer,
                         const at::Generator& generator, int64_t epoch, const std::string& config_yaml);

/// A checkpoint read back. Every failure (missing, truncated, not a checkpoint, weights that
/// do not fit the stored options) is an m2as::Error naming the file.
class VaeCheckpoint {
 public:
  static VaeCheckpoint read(const std::string& path);
  /// The same from the file's bytes (what a distributed run's main rank read and broadcast);
  /// `name` is the file the messages name.
  static VaeCheckpoint from_bytes(const std::string& bytes, const std::string& name);

  const torch_modules::M2VAEOptions& options() const { return *options_; }
  int64_t epoch() const { return epoch_; }
  const std::string& config_yaml() const { return config_yaml_; }
  const std::string& path() const { return path_; }

  /// A model built from the stored options with the stored weights.
  torch_modules::M2VAE make_model() const;
  void restore_optimizer(torch::optim::Optimizer& optimizer) const;
  void restore_generator(at::Generator& generator) const;

 private:
  static VaeCheckpoint load(const std::string& name,
                            const std::function<void(torch::serialize::InputArchive&)>& load_archive);
  std::string path_;
  std::shared_ptr<torch::serialize::InputArchive> archive_;
  std::shared_ptr<torch_modules::M2VAEOptions> options_;
  int64_t epoch_ = 0;
  std::string config_yaml_;
};

}  // namespace m2as::trainers
