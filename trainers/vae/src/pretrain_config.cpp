// The pretraining config onto the library's options (docs/design.md#interfaces, #m2vae, #data-sets).
#include "m2as/trainers/vae/pretrain_config.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "m2as/core/error.h"

namespace fs = std::filesystem;

namespace m2as::trainers {

PretrainConfig read_pretrain_config(Config& c) {
  PretrainConfig p;
  p.seed = static_cast<uint64_t>(c.get_int("seed", static_cast<int64_t>(p.seed), 0));
  p.threads = static_cast<int>(c.get_int("threads", p.threads, 1, 256));
  auto& d = p.data;
  d.dataset = c.get_choice("data.dataset", d.dataset, {"mog", "mnist-fashion", "env"});
  d.dir = c.get_string("data.dir", d.dir);
  auto& mog = d.mog;
  auto& mf = d.mnist_fashion;
  mog.samples(c.get_int("data.samples", mog.samples(), 10));
  c.check_memory("data.samples", mog.samples(), 4 * 4 * 8.0);  // 2 x 2 floats and a label, a few copies
  const double fraction = d.dataset == "mnist-fashion" ? mf.test_fraction() : mog.test_fraction();
  const double test_fraction = c.get_double("data.test_fraction", fraction, 1e-4, 0.5);
  const auto data_seed = static_cast<uint64_t>(c.get_int("data.seed", static_cast<int64_t>(p.seed), 0));
  mog.test_fraction(test_fraction).seed(data_seed);
  mf.test_fraction(test_fraction).seed(data_seed);
  mf.cache_dir(c.get_string("data.cache_dir", mf.cache_dir()));
  mf.fashion_dir(c.get_string("data.fashion_dir", mf.fashion_dir()));
  for (const auto& name : c.map_keys("model.likelihood"))
    p.likelihood[name] = c.get_enum("model.likelihood." + name, torch_modules::Likelihood::kGaussian);
  auto& m = p.model;
  m.latent_dim(c.get_int("model.latent_dim", m.latent_dim(), 1, 1024));
  m.trunk_hidden(c.get_int_list("model.trunk_hidden", m.trunk_hidden(), 1, 65536));
  if (m.trunk_hidden().empty())
    throw Error(
        fmt::format("{}: key 'model.trunk_hidden': expected at least one layer, got an empty list", c.source()));
  m.fusion_hidden(c.get_int_list("model.fusion_hidden", m.fusion_hidden(), 1, 65536));
  m.decoder_hidden(c.get_int_list("model.decoder_hidden", m.decoder_hidden(), 1, 65536));
  m.fusion(c.get_enum("model.fusion", m.fusion()));
  m.weighting(c.get_enum("model.weighting", m.weighting()));
  m.alpha(c.get_double("model.alpha", m.alpha(), 0.0));
  m.beta_norm(c.get_double("model.beta_norm", m.beta_norm(), 0.0));
  m.reencode_weight(c.get_double("model.reencode_weight", m.reencode_weight(), 0.0));
  auto& t = p.train;
  t.epochs(c.get_int("train.epochs", t.epochs(), 1));
  t.batch_size(c.get_int("train.batch_size", t.batch_size(), 1));
  t.lr(c.get_double("train.lr", t.lr(), 1e-12, 10.0));
  t.max_seconds(c.get_double("train.max_seconds", t.max_seconds(), 0.0));
  t.checkpoint_every(c.get_int("train.checkpoint_every", t.checkpoint_every(), 1));
  t.elbo_samples(c.get_int("eval.elbo_samples", t.elbo_samples(), 1, 1000));
  p.distributed = read_distributed_options(c);
  c.ignore({"world", "data.generate"});  // read by generate-data / render-world (trainers/world/world_config.h)
  c.check_no_unknown_keys();
  p.resolved_yaml = c.resolved_yaml();
  return p;
}

std::pair<data::Dataset, data::Dataset> load_pretrain_data(const DataConfig& d) {
  if (!d.dir.empty()) {
    auto train = data::load_dataset((fs::path(d.dir) / data::kTrainFile).string());
    data::DatasetSchema schema;
    for (const auto& m : train.modalities) schema.modalities.emplace_back(m, train.dim(m));
    auto test = data::load_dataset((fs::path(d.dir) / data::kTestFile).string(), schema);
    return {std::move(train), std::move(test)};
  }
  if (d.dataset == "mog") return data::make_mog(d.mog);
  if (d.dataset == "mnist-fashion") return data::make_mnist_fashion(d.mnist_fashion);
  throw Error(
      fmt::format("data set '{}' is read from a folder: set data.dir (made by `m2as "
                  "generate-data --config configs/env.yaml --out DIR`)",
                  d.dataset));
}

torch_modules::M2VAEOptions make_vae_options(const PretrainConfig& c, const data::Dataset& ds) {
  std::vector<torch_modules::ModalitySpec> mods;
  for (const auto& name : ds.modalities) {
    auto it = c.likelihood.find(name);
    mods.push_back({name, ds.dim(name), it != c.likelihood.end() ? it->second : torch_modules::Likelihood::kGaussian});
  }
  for (const auto& [name, _] : c.likelihood)
    if (std::find(ds.modalities.begin(), ds.modalities.end(), name) == ds.modalities.end())
      throw Error(fmt::format("key 'model.likelihood.{}': the data set has no modality '{}'", name, name));
  torch_modules::M2VAEOptions o = c.model;
  return o.modalities(mods);
}

}  // namespace m2as::trainers
