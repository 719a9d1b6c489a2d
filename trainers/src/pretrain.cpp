// `m2as pretrain`: the M²VAE training loop (docs/design.md#m2vae), its config and its run folder.
#include "m2as/trainers/pretrain.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include "m2as/data/mnist_fashion.h"
#include "m2as/data/mog.h"

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/plot.h"
#include "m2as/trainers/report.h"
#include "m2as/trainers/vae_evaluation.h"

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
  c.ignore({"world", "data.generate"});  // read by generate-data / render-world (trainers/env_config.h)
  c.check_no_unknown_keys();
  p.resolved_yaml = c.resolved_yaml();
  return p;
}

std::pair<data::Dataset, data::Dataset> load_pretrain_data(const DataConfig& d) {
  if (!d.dir.empty()) {
    auto train = data::load_dataset((fs::path(d.dir) / "train.pt").string());
    data::DatasetSchema schema;
    for (const auto& m : train.modalities) schema.modalities.emplace_back(m, train.dim(m));
    auto test = data::load_dataset((fs::path(d.dir) / "test.pt").string(), schema);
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

namespace {

std::vector<torch::Tensor> rows(const std::vector<torch::Tensor>& x, const torch::Tensor& index) {
  std::vector<torch::Tensor> out;
  for (const auto& t : x) out.push_back(t.index_select(0, index));
  return out;
}

// Mean of every loss term over a whole split (no gradient), in chunks. Each rank of `group` takes
// its rows of every chunk with the noise the whole chunk would draw (NoiseRows), so the means
// equal a single process's up to rounding.
std::map<std::string, double> split_loss(torch_modules::M2VAE& model, const std::vector<torch::Tensor>& x,
                                         uint64_t seed, ProcessGroup& group) {
  torch::NoGradGuard no_grad;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const int64_t N = x[0].size(0), chunk = 4096;
  std::map<std::string, double> sums;
  for (int64_t b = 0; b < N; b += chunk) {
    const int64_t e = std::min(N, b + chunk);
    const auto [lo, hi] = shard_rows(e - b, group.rank(), group.world_size());
    // A rank without rows still draws the chunk's noise (on one row, not counted).
    std::vector<torch::Tensor> xb;
    for (const auto& t : x) xb.push_back(hi > lo ? t.slice(0, b + lo, b + hi) : t.slice(0, b, b + 1));
    auto loss = model->loss(xb, gen, {hi > lo ? lo : 0, e - b});
    if (hi == lo) continue;
    sums["total"] += loss.total.item<double>() * (hi - lo);
    for (const auto& [k, v] : loss.terms) sums[k] += v.item<double>() * (hi - lo);
  }
  std::vector<double> values;
  for (const auto& [k, v] : sums) values.push_back(v);
  auto reduced = torch::tensor(values, torch::kDouble);
  group.allreduce_sum({reduced});
  size_t i = 0;
  for (auto& [k, v] : sums) v = reduced[static_cast<int64_t>(i++)].item<double>() / static_cast<double>(N);
  return sums;
}

[[noreturn]] void throw_bad_loss(double total, const std::map<std::string, double>& terms, int64_t epoch, int64_t batch,
                                 const std::string& ckpt_path) {
  std::string bad;
  for (const auto& [k, v] : terms)
    if (!std::isfinite(v)) bad += " " + k;
  throw Error(
      fmt::format("pretrain: the loss is not finite ({}) at epoch {}, batch {} (non-finite terms:{}); "
                  "stopped, the last good checkpoint {} is kept (lower train.lr?)",
                  total, epoch, batch, bad.empty() ? " total" : bad,
                  fs::exists(ckpt_path) ? ckpt_path : std::string("(none yet)")));
}

std::vector<torch::Tensor> gradients(torch_modules::M2VAE& model) {
  std::vector<torch::Tensor> grads;
  for (auto p : model->parameters()) {
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad());
  }
  return grads;
}

}  // namespace

const std::vector<std::string>& pretrain_resume_keys() {
  static const std::vector<std::string> keys{"threads", "train.epochs", "train.max_seconds", "train.checkpoint_every",
                                             "distributed."};
  return keys;
}

void run_pretrain(const PretrainConfig& cfg, const std::string& out_dir, const RunFolderOptions& folder) {
  const bool resume = folder.resume();
  torch::set_num_threads(cfg.threads);
  ProcessGroup group = ProcessGroup::join(cfg.distributed);
  // Before any work, on the main rank (the one that holds the folder), its verdict on every rank:
  // never over another run by accident.
  read_on_main(group, [&] {
    check_run_folder(out_dir, folder, "pretrain");
    return std::string();
  });
  const bool main = group.is_main();
  const int W = group.world_size();
  const auto t0 = std::chrono::steady_clock::now();

  auto [train, test] = load_pretrain_data(cfg.data);
  const auto options = make_vae_options(cfg, train);
  const std::string ckpt_path = (fs::path(out_dir) / "checkpoint.pt").string();
  const std::string metrics_path = (fs::path(out_dir) / "metrics.csv").string();

  torch::manual_seed(cfg.seed);
  torch_modules::M2VAE model(options);
  auto optimizer = std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(cfg.train.lr()));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(cfg.seed);
  int64_t start_epoch = 0;
  if (resume) {
    // The main rank reads the file; every rank restores the same model, Adam state and generator.
    // The latest checkpoint, or the previous one when the latest is damaged (trainers/checkpoint.h).
    ResumeCheckpoint picked = pick_resume_checkpoint(
        group, ckpt_path, [](const std::string& b, const std::string& n) { VaeCheckpoint::from_bytes(b, n); });
    auto ck = VaeCheckpoint::from_bytes(picked.bytes, picked.path);
    if (vae_options_to_yaml(ck.options()) != vae_options_to_yaml(options))
      throw Error(
          fmt::format("{}: --resume with a different model: the checkpoint holds\n{}\nthe "
                      "config asks for\n{}",
                      ckpt_path, vae_options_to_yaml(ck.options()), vae_options_to_yaml(options)));
    check_resume_config(picked.path, ck.config_yaml(), cfg.resolved_yaml, pretrain_resume_keys());
    model = ck.make_model();
    optimizer = std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(cfg.train.lr()));
    ck.restore_optimizer(*optimizer);
    ck.restore_generator(gen);
    start_epoch = ck.epoch();
    fmt::print(stderr, "{}pretrain: resuming {} at epoch {}\n", group.tag(), ckpt_path, start_epoch);
  }
  // Every rank starts from rank 0's parameters (the same seed already gives them; this makes sure).
  group.broadcast(model->parameters());
  // The run folder only now that every input has been read and checked: a refused command writes
  // nothing. The inputs are hashed first, so that --force can neither remove nor change them.
  nlohmann::json provenance;
  if (main) {
    auto inputs = folder.inputs();
    if (!cfg.data.dir.empty())
      for (const char* split : {"train.pt", "test.pt"})
        inputs.push_back({std::string("data/") + split, (fs::path(cfg.data.dir) / split).string()});
    provenance = run_provenance(inputs, cfg.threads);
    if (folder.force()) clear_run_folder(out_dir, inputs);
  }
  prepare_run_folder(group, out_dir, ckpt_path);

  const auto x_train = model_inputs(model, train), x_test = model_inputs(model, test);
  // Column names from one evaluation of the loss (same terms in every epoch).
  std::vector<std::string> terms{"total"};
  {
    ProcessGroup single;
    for (const auto& [k, _] :
         split_loss(model, rows(x_test, torch::arange(std::min<int64_t>(2, test.size()))), 0, single))
      if (k != "total") terms.push_back(k);
  }
  std::vector<std::string> columns{"epoch", "seconds", "samples_per_second"};
  for (const auto& split : {"train", "test"})
    for (const auto& t : terms) columns.push_back(std::string(split) + "/" + t);
  std::optional<CsvWriter> csv;
  if (main) {
    if (resume) keep_csv_rows_up_to(metrics_path, start_epoch);
    csv.emplace(metrics_path, columns, resume && fs::exists(metrics_path));
    // After the metrics file opened: a resume it refuses (another header) leaves these as they were.
    write_file_atomic((fs::path(out_dir) / "config.yaml").string(), cfg.resolved_yaml);
    write_run_provenance(out_dir, provenance, resume);
  }

  fmt::print(stderr, "{}pretrain: {} on {} ({} train / {} test samples), subsets {}, {} threads{}\n", group.tag(),
             enum_name(cfg.model.fusion()), cfg.data.dataset, train.size(), test.size(),
             fmt::join(model->subset_names(), " "), cfg.threads,
             group.distributed() ? fmt::format(", {} processes (each its share of every batch)", W) : "");
  Progress progress("pretrain", cfg.train.epochs(), "epoch", "samples");
  const int64_t N = train.size(), B = cfg.train.batch_size();
  int64_t epoch = start_epoch;
  while (epoch < cfg.train.epochs()) {
    model->train();
    const auto epoch_start = std::chrono::steady_clock::now();
    auto perm = torch::randperm(N, gen);  // the same on every rank: one generator, one seed
    std::map<std::string, double> sums;
    for (int64_t b = 0; b < N; b += B) {
      const int64_t e = std::min(N, b + B);
      // This rank's rows [lo, hi) of the global batch, with the noise the whole batch draws; a
      // rank without rows draws it on one row whose gradient counts zero.
      const auto [lo, hi] = shard_rows(e - b, group.rank(), W);
      const int64_t n = hi - lo;
      auto loss = model->loss(rows(x_train, n > 0 ? perm.slice(0, b + lo, b + hi) : perm.slice(0, b, b + 1)), gen,
                              {n > 0 ? lo : 0, e - b});
      const double total = loss.total.item<double>();
      std::map<std::string, double> values;
      for (const auto& [k, v] : loss.terms) values[k] = v.item<double>();
      if (!group.distributed()) {
        if (!std::isfinite(total)) throw_bad_loss(total, values, epoch + 1, b / B, ckpt_path);
        optimizer->zero_grad();
        loss.total.backward();
      } else {
        // Σ over ranks of (n / |batch|) ∇loss_rank = ∇ of the global batch's mean loss.
        const double share = static_cast<double>(n) / static_cast<double>(e - b);
        optimizer->zero_grad();
        (loss.total * share).backward();
        auto reduced = gradients(model);
        auto global_loss = torch::tensor({n > 0 ? static_cast<float>(total * share) : 0.0f});
        reduced.push_back(global_loss);
        group.allreduce_sum(reduced);  // every rank decides alike on the global batch's loss
        if (!std::isfinite(global_loss.item<double>()))
          throw_bad_loss(global_loss.item<double>(), values, epoch + 1, b / B, ckpt_path);
      }
      optimizer->step();
      if (cfg.distributed.check_parameters())
        group.check_equal(model->parameters(),
                          fmt::format("the parameters after epoch {}, batch {}", epoch + 1, b / B));
      if (n == 0) continue;
      sums["total"] += total * n;
      for (const auto& [k, v] : values) sums[k] += v * n;
    }
    if (group.distributed()) {  // the epoch's train metrics over every rank's rows
      std::vector<double> v;
      for (const auto& t : terms) v.push_back(sums[t]);
      auto reduced = torch::tensor(v, torch::kDouble);
      group.allreduce_sum({reduced});
      for (size_t i = 0; i < terms.size(); ++i) sums[terms[i]] = reduced[static_cast<int64_t>(i)].item<double>();
    }
    ++epoch;
    const double epoch_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - epoch_start).count();
    model->eval();
    const auto test_loss = split_loss(model, x_test, cfg.seed * 1000003u + static_cast<uint64_t>(epoch), group);
    std::map<std::string, double> row{
        {"epoch", static_cast<double>(epoch)}, {"seconds", epoch_seconds}, {"samples_per_second", N / epoch_seconds}};
    for (const auto& t : terms) {
      row["train/" + t] = sums[t] / static_cast<double>(N);
      row["test/" + t] = test_loss.at(t);
    }
    if (main) {
      csv->write_row(row);
      if (epoch % cfg.train.checkpoint_every() == 0 || epoch == cfg.train.epochs())
        save_vae_checkpoint(ckpt_path, model, *optimizer, gen, epoch, cfg.resolved_yaml);
      progress.update(epoch, N, {{"loss", row["train/total"]}, {"test", row["test/total"]}});
    }
    // SIGINT / SIGTERM: stop here, with a checkpoint of this epoch (core/interrupt.h).
    if (const int sig = agreed_interrupt(group); sig != 0 && epoch < cfg.train.epochs()) {
      if (main && epoch % cfg.train.checkpoint_every() != 0)
        save_vae_checkpoint(ckpt_path, model, *optimizer, gen, epoch, cfg.resolved_yaml);
      throw Interrupted(sig, fmt::format("pretrain: stopped by {} after epoch {} of {}; {} holds that epoch: run the "
                                         "same command with --resume (not --force) to continue",
                                         signal_name(sig), epoch, cfg.train.epochs(), ckpt_path));
    }
    if (cfg.train.max_seconds() > 0) {  // the main rank's clock decides for every rank
      auto stop = torch::tensor(
          {main && progress.elapsed_seconds() > cfg.train.max_seconds() && epoch < cfg.train.epochs() ? 1 : 0},
          torch::kInt);
      group.broadcast({stop});
      if (stop.item<int>() != 0) {
        if (main) {
          fmt::print(stderr, "pretrain: train.max_seconds = {} reached after epoch {}\n", cfg.train.max_seconds(),
                     epoch);
          save_vae_checkpoint(ckpt_path, model, *optimizer, gen, epoch, cfg.resolved_yaml);
        }
        break;
      }
    }
  }
  if (!main) {  // only the main rank writes the run folder
    fmt::print(stderr, "{}pretrain: done ({} epochs); rank 0 writes {}\n", group.tag(), epoch, out_dir);
    return;
  }

  auto ev = evaluate_vae(model, train, test, cfg.train.elbo_samples(), cfg.seed + 7);
  // latent.png: every subset encoder's test means, coloured by class, its coherence in the title.
  std::vector<ScatterPanel> panels;
  for (const auto& name : model->subset_names())
    panels.push_back({fmt::format("q(z|{}) test means: coherence {:.3f}", name, ev.coherence[name]),
                      ev.test_means[name].slice(1, 0, std::min<int64_t>(2, cfg.model.latent_dim())), test.labels,
                      "z[0] (mean)", "z[1] (mean)"});
  if (cfg.model.latent_dim() >= 2) plot_scatter_panels(panels, (fs::path(out_dir) / "latent.png").string());
  // loss.png: every loss term, train and test, against epochs (all of metrics.csv: a resumed run too).
  const auto metrics = read_csv_columns(metrics_path);
  std::vector<LinePanel> loss_panels;
  for (const auto& t : terms) {
    LinePanel panel{t == "total" ? std::string("total loss (the objective)") : "term " + t, "per sample", {}};
    for (const char* split : {"train", "test"}) {
      const auto it = metrics.find(std::string(split) + "/" + t);
      if (it != metrics.end() && metrics.count("epoch"))
        panel.series.push_back(Series{split, metrics.at("epoch"), it->second});
    }
    loss_panels.push_back(panel);
  }
  plot_line_panels(loss_panels,
                   "M2VAE loss terms (" + enum_name(cfg.model.fusion()) + ", " + enum_name(cfg.model.weighting()) +
                       "), mean per sample",
                   "epoch", (fs::path(out_dir) / "loss.png").string(), 420, 280, 3);

  nlohmann::json summary;
  summary["test_elbo"] = ev.test_elbo;
  summary["coherence_accuracy"] = ev.coherence;
  summary["cross_reconstruction_mse"] = ev.cross_reconstruction_mse;
  summary["epochs"] = epoch;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  summary["seconds"] = seconds;
  summary["dataset"] = cfg.data.dataset;
  summary["fusion"] = enum_name(cfg.model.fusion());
  summary["weighting"] = enum_name(cfg.model.weighting());
  summary["threads"] = cfg.threads;
  summary["processes"] = W;
  summary["seed"] = cfg.seed;
  summary["train_samples"] = train.size();
  summary["test_samples"] = test.size();
  write_file_atomic((fs::path(out_dir) / "summary.json").string(), summary.dump(2) + "\n");

  std::string table = "subset            test ELBO   coherence\n";
  for (const auto& name : model->subset_names())
    table += fmt::format("{:<16} {:>10.4f}   {:>9.4f}\n", name, ev.test_elbo[name], ev.coherence[name]);
  fmt::print(stderr, "pretrain: done in {} ({} epochs); {}\n{}", format_duration(seconds), epoch, out_dir, table);
}

}  // namespace m2as::trainers
