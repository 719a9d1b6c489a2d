// M²VAE checkpoints (docs/design.md#m2vae): the stored form and its validation.
#include "m2as/trainers/vae/vae_checkpoint.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/data/torch_file.h"
#include "m2as/torch_modules/adam_state.h"
#include "m2as/trainers/run/checkpoint_file.h"

namespace m2as::trainers {

std::string vae_options_to_yaml(const torch_modules::M2VAEOptions& o) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "modalities" << YAML::Value << YAML::BeginSeq;
  for (const auto& m : o.modalities())
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << m.name << YAML::Key << "size"
        << YAML::Value << m.size << YAML::Key << "likelihood" << YAML::Value << enum_name(m.likelihood) << YAML::EndMap;
  out << YAML::EndSeq;
  out << YAML::Key << "latent_dim" << YAML::Value << o.latent_dim();
  out << YAML::Key << "trunk_hidden" << YAML::Value << YAML::Flow << o.trunk_hidden();
  out << YAML::Key << "fusion_hidden" << YAML::Value << YAML::Flow << o.fusion_hidden();
  out << YAML::Key << "decoder_hidden" << YAML::Value << YAML::Flow << o.decoder_hidden();
  out << YAML::Key << "fusion" << YAML::Value << enum_name(o.fusion());
  out << YAML::Key << "weighting" << YAML::Value << enum_name(o.weighting());
  out << YAML::Key << "alpha" << YAML::Value << o.alpha();
  out << YAML::Key << "beta_norm" << YAML::Value << o.beta_norm();
  out << YAML::Key << "reencode_weight" << YAML::Value << o.reencode_weight();
  out << YAML::EndMap;
  return out.c_str();
}

torch_modules::M2VAEOptions vae_options_from_yaml(const std::string& yaml, const std::string& where) {
  try {
    YAML::Node n = YAML::Load(yaml);
    std::vector<torch_modules::ModalitySpec> mods;
    for (const auto& m : n["modalities"]) {
      mods.push_back({m["name"].as<std::string>(), m["size"].as<int64_t>(),
                      parse_enum<torch_modules::Likelihood>(m["likelihood"].as<std::string>(),
                                                            where + ": model options: likelihood")});
    }
    if (mods.empty()) throw Error(fmt::format("{}: model options hold no modalities", where));
    return torch_modules::M2VAEOptions(mods)
        .latent_dim(n["latent_dim"].as<int64_t>())
        .trunk_hidden(n["trunk_hidden"].as<std::vector<int64_t>>())
        .fusion_hidden(n["fusion_hidden"].as<std::vector<int64_t>>())
        .decoder_hidden(n["decoder_hidden"].as<std::vector<int64_t>>())
        .fusion(parse_enum<torch_modules::Fusion>(n["fusion"].as<std::string>(), where + ": model options: fusion"))
        .weighting(parse_enum<torch_modules::Weighting>(n["weighting"].as<std::string>(),
                                                        where + ": model options: weighting"))
        .alpha(n["alpha"].as<double>())
        .beta_norm(n["beta_norm"].as<double>())
        .reencode_weight(n["reencode_weight"].as<double>());
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format("{}: model options are incomplete or malformed: {}", where, e.what()));
  }
}

namespace {

// Adam in the position-keyed form (torch_modules/adam_state.h: the same state, the same bytes);
// another optimizer in LibTorch's own.
void save_optimizer(torch::optim::Optimizer& optimizer, torch::serialize::OutputArchive& archive) {
  if (auto* adam = dynamic_cast<torch::optim::Adam*>(&optimizer))
    torch_modules::save_adam_state(*adam, archive);
  else
    optimizer.save(archive);
}

void load_optimizer(torch::optim::Optimizer& optimizer, torch::serialize::InputArchive& archive) {
  if (auto* adam = dynamic_cast<torch::optim::Adam*>(&optimizer))
    torch_modules::load_adam_state(*adam, archive);
  else
    optimizer.load(archive);
}

}  // namespace

void save_vae_checkpoint(const std::string& path, torch_modules::M2VAE& model, torch::optim::Optimizer& optimizer,
                         const at::Generator& generator, int64_t epoch, const std::string& config_yaml) {
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string("m2as-vae-checkpoint-1")));
  archive.write("options", c10::IValue(vae_options_to_yaml(model->options())));
  archive.write("config", c10::IValue(config_yaml));
  archive.write("epoch", c10::IValue(epoch));
  torch::serialize::OutputArchive model_archive, optimizer_archive;
  model->save(model_archive);
  save_optimizer(optimizer, optimizer_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", optimizer_archive);
  archive.write("rng", generator.get_state());
  save_archive(archive, path);
}

VaeCheckpoint VaeCheckpoint::read(const std::string& path) {
  return from_bytes(data::read_torch_file(path, "checkpoint").bytes, path);
}

VaeCheckpoint VaeCheckpoint::from_bytes(const std::string& bytes, const std::string& name) {
  // The container first, then every tensor against its storage (data/torch_file.h).
  const m2as::ZipSummary zip = data::check_torch_bytes(bytes, name, "checkpoint");
  return load(name, [&](torch::serialize::InputArchive& a) {
    const data::ReadBuffers read;
    a.load_from(bytes.data(), bytes.size());
    data::check_archive_storage(a, zip.largest_entry, read, name);
  });
}

VaeCheckpoint VaeCheckpoint::load(const std::string& path,
                                  const std::function<void(torch::serialize::InputArchive&)>& load_archive) {
  VaeCheckpoint ck;
  ck.path_ = path;
  ck.archive_ = std::make_shared<torch::serialize::InputArchive>();
  try {
    load_archive(*ck.archive_);
    c10::IValue format, options, config, epoch;
    ck.archive_->read("format", format);
    if (!format.isString() || format.toStringRef() != "m2as-vae-checkpoint-1")
      throw Error(fmt::format("{}: not an m2as M²VAE checkpoint (format tag missing or different)", path));
    ck.archive_->read("options", options);
    ck.archive_->read("config", config);
    ck.archive_->read("epoch", epoch);
    ck.options_ = std::make_shared<torch_modules::M2VAEOptions>(vae_options_from_yaml(options.toStringRef(), path));
    ck.config_yaml_ = config.toStringRef();
    ck.epoch_ = epoch.toInt();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // an intact LibTorch file without our fields (a data set, a TorchScript module)
    throw Error(fmt::format("{}: not an m2as M²VAE checkpoint ({})", path, data::error_text(e, 200)));
  }
  return ck;
}

torch_modules::M2VAE VaeCheckpoint::make_model() const {
  torch_modules::M2VAE model(*options_);
  try {
    torch::serialize::InputArchive model_archive;
    archive_->read("model", model_archive);
    model->load(model_archive);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: model weights do not fit the stored options ({})", path_, data::error_text(e)));
  }
  return model;
}

void VaeCheckpoint::restore_optimizer(torch::optim::Optimizer& optimizer) const {
  try {
    torch::serialize::InputArchive optimizer_archive;
    archive_->read("optimizer", optimizer_archive);
    load_optimizer(optimizer, optimizer_archive);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: optimizer state is missing or does not fit ({})", path_, data::error_text(e)));
  }
}

void VaeCheckpoint::restore_generator(at::Generator& generator) const {
  torch::Tensor state;
  try {
    archive_->read("rng", state);
    generator.set_state(state);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: RNG state is missing or malformed ({})", path_, data::error_text(e)));
  }
}

}  // namespace m2as::trainers
