// M²VAE checkpoints: the stored form and its validation.
#include "m2as/trainers/checkpoint.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/torch_file.h"
#include "m2as/torch_modules/adam_state.h"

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

std::string previous_checkpoint_path(const std::string& path) {
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + ".previous" + p.extension().string())).string();
}

namespace {

// The current checkpoint becomes the previous one: a hard link under a temporary name, renamed
// over the old previous one (a copy where the file system has no hard links).
void keep_previous(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return;
  const std::string previous = previous_checkpoint_path(path);
  const std::string link = previous + ".link.tmp";
  fs::remove(link, ec);
  fs::create_hard_link(path, link, ec);
  if (ec) {
    write_file_atomic(previous, data::read_torch_file(path, "checkpoint").bytes);
    return;
  }
  fs::rename(link, previous, ec);
  if (ec) {
    fs::remove(link, ec);
    throw Error(fmt::format("{}: cannot keep the previous checkpoint as '{}': {}", path, previous, ec.message()));
  }
}

}  // namespace

ResumeCheckpoint pick_resume_checkpoint(const std::string& path,
                                        const std::function<void(const std::string&, const std::string&)>& parse) {
  namespace fs = std::filesystem;
  const auto attempt = [&](const std::string& file, std::string& why) -> std::optional<ResumeCheckpoint> {
    try {
      ResumeCheckpoint ck{file, data::read_torch_file(file, "checkpoint").bytes};
      parse(ck.bytes, file);
      return ck;
    } catch (const Error& e) {
      why = e.what();
      return std::nullopt;
    }
  };
  std::string latest_why, previous_why;
  if (auto ck = attempt(path, latest_why)) return *ck;
  const std::string previous = previous_checkpoint_path(path);
  std::error_code ec;
  if (!fs::exists(previous, ec)) throw Error(latest_why);  // nothing to fall back to: the latest's own error
  auto ck = attempt(previous, previous_why);
  if (!ck)
    throw Error(
        fmt::format("{}: cannot resume: the latest checkpoint does not read ({}) and neither does the "
                    "previous one ({})",
                    path, latest_why, previous_why));
  if (fs::exists(path, ec)) {
    const std::filesystem::path p(path);
    const std::string damaged = (p.parent_path() / (p.stem().string() + ".damaged" + p.extension().string())).string();
    fs::rename(path, damaged, ec);
    fmt::print(stderr,
               "m2as: {}\nm2as: resuming from the previous checkpoint {} instead (the damaged file is kept as {})\n",
               latest_why, previous, damaged);
  } else {
    fmt::print(stderr, "m2as: {}\nm2as: resuming from the previous checkpoint {} instead\n", latest_why, previous);
  }
  return *ck;
}

void save_archive(torch::serialize::OutputArchive& archive, const std::string& path, bool keep_previous_file) {
  // Serialised in memory first: the bytes then depend on the contents only (a file written by
  // LibTorch names its zip folder after the temporary file), so the same run gives the same file.
  std::ostringstream out;
  try {
    archive.save_to(out);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: cannot write the checkpoint: {}", path,
                            std::string(e.what_without_backtrace()).substr(0, 200)));
  }
  if (keep_previous_file) keep_previous(path);
  write_file_atomic(path, out.str());
}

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
  } catch (const c10::Error& e) {  // an intact LibTorch file, but no module archive (a data set, say)
    std::string why = e.what_without_backtrace();
    throw Error(fmt::format("{}: not an m2as M²VAE checkpoint ({})", path,
                            why.substr(0, std::min(why.find('\n'), size_t{200}))));
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // e.g. a TorchScript module without our fields
    throw Error(fmt::format("{}: not an m2as M²VAE checkpoint ({})", path, std::string(e.what()).substr(0, 200)));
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
    throw Error(fmt::format("{}: model weights do not fit the stored options ({})", path_,
                            std::string(e.what_without_backtrace()).substr(0, 200)));
  }
  return model;
}

void VaeCheckpoint::restore_optimizer(torch::optim::Optimizer& optimizer) const {
  try {
    torch::serialize::InputArchive optimizer_archive;
    archive_->read("optimizer", optimizer_archive);
    load_optimizer(optimizer, optimizer_archive);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: optimizer state is missing or does not fit ({})", path_,
                            std::string(e.what_without_backtrace()).substr(0, 200)));
  }
}

void VaeCheckpoint::restore_generator(at::Generator& generator) const {
  torch::Tensor state;
  try {
    archive_->read("rng", state);
    generator.set_state(state);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: RNG state is missing or malformed ({})", path_,
                            std::string(e.what_without_backtrace()).substr(0, 200)));
  }
}

}  // namespace m2as::trainers
