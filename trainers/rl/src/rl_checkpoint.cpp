// Active-sensing checkpoints (docs/design.md#dqn, #reliability): the stored form and its validation.
#include "m2as/trainers/rl/rl_checkpoint.h"

#include <fmt/format.h>

#include <cstring>
#include <filesystem>
#include <sstream>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/torch_file.h"
#include "m2as/trainers/run/checkpoint_file.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace m2as::trainers {
namespace {

const char* kFormat = "m2as-rl-checkpoint-1";

}  // namespace

void save_rl_checkpoint(const std::string& path, const TrainedRun& run, const RLCheckpointSave& what) {
  torch::serialize::OutputArchive archive, vae_archive, agent_archive, replay_archive;
  archive.write("format", c10::IValue(std::string(kFormat)));
  archive.write("config", c10::IValue(run.config.resolved_yaml));
  archive.write("round", c10::IValue(what.round()));
  archive.write("vae_options", c10::IValue(vae_options_to_yaml(run.vae->options())));
  run.vae->save(vae_archive);
  archive.write("vae", vae_archive);
  archive.write("classifier_means", run.classifier.means());
  archive.write("classifier_variances", run.classifier.variances());
  archive.write("classifier_log_prior", run.classifier.log_prior());
  if (run.belief.defined()) {
    // The class filter: per modality its class likelihood, [M, C, D], and the class prior [C].
    std::vector<torch::Tensor> means, vars;
    for (const auto& nb : run.belief.by_modality()) {
      means.push_back(nb.means());
      vars.push_back(nb.variances());
    }
    archive.write("class_likelihood_means", torch::stack(means));
    archive.write("class_likelihood_variances", torch::stack(vars));
    archive.write("class_log_prior", run.belief.log_prior());
  }
  run.agent->save(agent_archive);
  archive.write("agent", agent_archive);
  if (run.curiosity) {
    torch::serialize::OutputArchive curiosity_archive;
    run.curiosity->save(curiosity_archive);
    archive.write("curiosity", curiosity_archive);
  }
  archive.write("has_replay", c10::IValue(what.replay() != nullptr));
  if (what.replay()) {
    what.replay()->save(replay_archive);
    archive.write("replay", replay_archive);
  }
  const auto& parts = what.rank_parts();
  if (!parts.empty()) {
    archive.write("world_size", c10::IValue(static_cast<int64_t>(parts.size() + 1)));
    for (size_t r = 0; r < parts.size(); ++r) {
      auto bytes = torch::empty({static_cast<int64_t>(parts[r].size())}, torch::kUInt8);
      std::memcpy(bytes.data_ptr(), parts[r].data(), parts[r].size());
      archive.write(fmt::format("rank_{}", r + 1), bytes);
    }
  }
  save_archive(archive, path, what.keep_previous());
}

std::string rank_part_bytes(const agents::DQNAgent& agent, const agents::ReplayBuffer& replay,
                            const agents::Curiosity* curiosity) {
  torch::serialize::OutputArchive part, replay_archive;
  replay.save(replay_archive);
  part.write("replay", replay_archive);
  part.write("generator", agent.generator().get_state());
  if (curiosity) {  // the rank's own batches and reward moments (its ICM is rank 0's)
    part.write("curiosity_generator", curiosity->generator().get_state());
    part.write("curiosity_moments", curiosity->moments().state());
  }
  std::ostringstream out;
  part.save_to(out);
  return out.str();
}

RLCheckpoint RLCheckpoint::read(const std::string& path) {
  return from_bytes(data::read_torch_file(path, "checkpoint").bytes, path);
}

RLCheckpoint RLCheckpoint::from_bytes(std::string bytes, const std::string& name) {
  // The container first, then every tensor against its storage (data/torch_file.h).
  const m2as::ZipSummary zip = data::check_torch_bytes(bytes, name, "checkpoint");
  auto kept = std::make_shared<const std::string>(std::move(bytes));
  auto ck = load(name, [&](torch::serialize::InputArchive& a) {
    const data::ReadBuffers read;
    a.load_from(kept->data(), kept->size());
    data::check_archive_storage(a, zip.largest_entry, read, name);
  });
  ck.bytes_ = kept;
  return ck;
}

RLCheckpoint RLCheckpoint::load(const std::string& path,
                                const std::function<void(torch::serialize::InputArchive&)>& load_archive) {
  RLCheckpoint ck;
  ck.path_ = path;
  ck.archive_ = std::make_shared<torch::serialize::InputArchive>();
  try {
    load_archive(*ck.archive_);
    c10::IValue format, config, round, vae_options, has_replay, world_size;
    if (!ck.archive_->try_read("format", format) || !format.isString() || format.toStringRef() != kFormat)
      throw Error(
          fmt::format("{}: not an m2as active-sensing checkpoint (format tag missing or different; "
                      "an M2VAE checkpoint of `m2as pretrain` goes to --vae)",
                      path));
    ck.archive_->read("config", config);
    ck.archive_->read("round", round);
    ck.archive_->read("vae_options", vae_options);
    ck.archive_->read("has_replay", has_replay);
    ck.config_yaml_ = config.toStringRef();
    ck.round_ = round.toInt();
    ck.vae_options_ = vae_options.toStringRef();
    ck.has_replay_ = has_replay.toBool();
    if (ck.archive_->try_read("world_size", world_size)) ck.world_size_ = world_size.toInt();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // an intact LibTorch file, but no module archive (a data set, say)
    throw Error(fmt::format("{}: not an m2as active-sensing checkpoint ({})", path, data::error_text(e)));
  }
  return ck;
}

torch_modules::M2VAE RLCheckpoint::make_vae() const {
  torch_modules::M2VAE vae(vae_options_from_yaml(vae_options_, path_));
  try {
    torch::serialize::InputArchive a;
    archive_->read("vae", a);
    vae->load(a);
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the stored M2VAE weights do not fit its options ({})", path_, data::error_text(e)));
  }
  return vae;
}

torch_modules::GaussianNaiveBayes RLCheckpoint::classifier() const {
  torch::Tensor means, variances, log_prior;
  try {
    archive_->read("classifier_means", means);
    archive_->read("classifier_variances", variances);
    archive_->read("classifier_log_prior", log_prior);
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the classifier is missing ({})", path_, data::error_text(e)));
  }
  torch_modules::GaussianNaiveBayes gnb;
  gnb.set_state(means, variances, log_prior);
  return gnb;
}

envs::ClassBelief RLCheckpoint::class_belief() const {
  torch::Tensor means, variances, prior;
  try {
    if (archive_->try_read("class_likelihood_means", means)) {
      archive_->read("class_likelihood_variances", variances);
      archive_->read("class_log_prior", prior);
    } else {
      // Checkpoints before the filter stored a classifier per subset mask, [2^M, C, D] and [2^M, C]; the filter's
      // likelihoods are its single-modality ones (masks 1, 2, 4, ...) and the prior is entry 0.
      torch::Tensor priors;
      if (!archive_->try_read("belief_means", means)) return {};
      archive_->read("belief_variances", variances);
      archive_->read("belief_log_priors", priors);
      if (means.dim() != 3 || priors.dim() != 2 || priors.size(0) != means.size(0) ||
          variances.sizes() != means.sizes())
        throw Error("the shapes do not match");
      std::vector<int64_t> singles;
      for (int64_t s = 1; s < means.size(0); s <<= 1) singles.push_back(s);
      auto idx = torch::tensor(singles);
      means = means.index_select(0, idx);
      variances = variances.index_select(0, idx);
      prior = priors[0];
    }
    if (means.dim() != 3 || variances.sizes() != means.sizes() || prior.dim() != 1 || prior.size(0) != means.size(1))
      throw Error("the shapes do not match");
    std::vector<torch_modules::GaussianNaiveBayes> by(static_cast<size_t>(means.size(0)));
    for (int64_t m = 0; m < means.size(0); ++m) by[m].set_state(means[m], variances[m], prior);
    return envs::ClassBelief(std::move(by), prior);
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the class belief is damaged ({})", path_, data::error_text(e)));
  }
}

void RLCheckpoint::restore_agent(agents::DQNAgent& agent) const {
  try {
    torch::serialize::InputArchive a;
    archive_->read("agent", a);
    agent.load(a);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", path_, e.what()));
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the agent does not fit the config ({})", path_, data::error_text(e)));
  }
}

void RLCheckpoint::restore_replay(agents::ReplayBuffer& replay) const {
  if (!has_replay_) throw Error(fmt::format("{}: holds no replay contents", path_));
  try {
    torch::serialize::InputArchive a;
    archive_->read("replay", a);
    replay.load(a);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", path_, e.what()));
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the replay does not fit the config ({})", path_, data::error_text(e)));
  }
}

void RLCheckpoint::restore_curiosity(agents::Curiosity& curiosity) const {
  try {
    torch::serialize::InputArchive a;
    if (!archive_->try_read("curiosity", a))
      throw Error("holds no curiosity module (written by a run without curiosity.icm)");
    curiosity.load(a);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", path_, e.what()));
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: the curiosity module does not fit the config ({})", path_, data::error_text(e)));
  }
}

void RLCheckpoint::restore_rank(int rank, agents::DQNAgent& agent, agents::ReplayBuffer& replay,
                                agents::Curiosity* curiosity) const {
  if (rank == 0) return restore_replay(replay);
  if (rank >= world_size_)
    throw Error(fmt::format("{}: holds the state of {} process(es), not of rank {}", path_, world_size_, rank));
  try {
    torch::Tensor bytes, generator;
    archive_->read(fmt::format("rank_{}", rank), bytes);
    if (bytes.scalar_type() != torch::kUInt8 || bytes.dim() != 1) throw Error("expected a uint8 [n] tensor of bytes");
    bytes = bytes.contiguous();
    const std::string part_bytes(reinterpret_cast<const char*>(bytes.data_ptr()), static_cast<size_t>(bytes.numel()));
    const std::string where = fmt::format("{} (rank {}'s part)", path_, rank);
    const m2as::ZipSummary zip = data::check_torch_bytes(part_bytes, where, "checkpoint part");
    torch::serialize::InputArchive part, replay_archive;
    {
      const data::ReadBuffers read;
      part.load_from(part_bytes.data(), part_bytes.size());
      data::check_archive_storage(part, zip.largest_entry, read, where);
    }
    part.read("replay", replay_archive);
    replay.load(replay_archive);
    part.read("generator", generator);
    agent.generator().set_state(generator);
    if (curiosity) {
      torch::Tensor curiosity_generator, moments;
      part.read("curiosity_generator", curiosity_generator);
      part.read("curiosity_moments", moments);
      curiosity->generator().set_state(curiosity_generator);
      curiosity->set_moments(moments);
    }
  } catch (const Error& e) {
    throw Error(fmt::format("{}: rank {}'s part: {}", path_, rank, e.what()));
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: rank {}'s part is damaged ({})", path_, rank, data::error_text(e)));
  }
}

TrainedRun RLCheckpoint::restore() const { return restore(std::vector<std::string>{}); }

TrainedRun RLCheckpoint::restore(const RLConfig& config) const { return restore(config, {}, /*curiosity=*/true); }

TrainedRun RLCheckpoint::restore(const std::vector<std::string>& sets) const {
  Config c = Config::parse(config_yaml_, path_ + " (its config)");
  for (const auto& set : sets) {
    const auto key = set.substr(0, set.find('='));
    const bool allowed = key == "seed" || key == "threads" || key.rfind("world.", 0) == 0 ||
                         key.rfind("env.", 0) == 0 || key.rfind("evaluate.", 0) == 0;
    if (!allowed)
      throw Error(
          fmt::format("--set {}: '{}' would change what was trained; a trained run can be evaluated with other "
                      "world.*, env.* and evaluate.* keys, seed and threads",
                      set, key));
    c.apply_override(set);
  }
  return restore(read_rl_config(c), sets, /*curiosity=*/false);
}

TrainedRun RLCheckpoint::restore(const RLConfig& config, const std::vector<std::string>& sets, bool curiosity) const {
  TrainedRun run;
  run.config = config;
  run.vae = make_vae();
  run.classifier = classifier();
  run.belief = class_belief();
  run.agent = std::make_unique<agents::DQNAgent>(run.config.agent_options(run.vae));
  try {
    restore_agent(*run.agent);
  } catch (const Error& e) {
    if (sets.empty()) throw;
    throw Error(fmt::format("{}: the trained network cannot serve the changed state ({}); the overrides were: {}",
                            path_, e.what(), fmt::join(sets, " ")));
  }
  if (run.config.curiosity.icm() && curiosity) {  // training goes on with it; an evaluation needs none
    run.curiosity = std::make_unique<agents::Curiosity>(run.config.curiosity_options(run.vae));
    restore_curiosity(*run.curiosity);
  }
  run.round = round_;
  return run;
}

}  // namespace m2as::trainers
