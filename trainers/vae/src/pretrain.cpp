// `m2as pretrain`: the M²VAE training loop (docs/design.md#m2vae) in its run folder
// (docs/design.md#run-folders): data-parallel over the ranks of a process group
// (docs/design.md#distributed), resumable, with a row and a progress line per epoch.
#include "m2as/trainers/vae/pretrain.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "m2as/core/error.h"
#include "m2as/trainers/plot/plot.h"
#include "m2as/trainers/run/run_session.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "m2as/trainers/vae/vae_evaluation.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

using Terms = std::map<std::string, double>;  // loss term -> value ("total" is the objective)

// What the epochs change: the model, Adam, the generator of the batches and their noise.
struct Pretraining {
  torch_modules::M2VAE model;
  std::unique_ptr<torch::optim::Adam> optimizer;
  at::Generator gen;
  int64_t epoch = 0;
};

// One row of pretrain's metrics.csv: the epoch, its training time and rate, and every loss term
// (nats per sample) on the train and test splits, in `terms` order.
CsvRow epoch_row(const std::vector<std::string>& terms, int64_t epoch, double seconds, double samples_per_second,
                 const Terms& train, const Terms& test) {
  CsvRow row{{"epoch", static_cast<double>(epoch)}, {"seconds", seconds}, {"samples_per_second", samples_per_second}};
  for (const auto* split : {&train, &test})
    for (const auto& t : terms) {
      const auto it = split->find(t);
      row.emplace_back(std::string(split == &train ? "train/" : "test/") + t,
                       it != split->end() ? std::optional<double>(it->second) : std::nullopt);
    }
  return row;
}

std::vector<torch::Tensor> rows(const std::vector<torch::Tensor>& x, const torch::Tensor& index) {
  std::vector<torch::Tensor> out;
  for (const auto& t : x) out.push_back(t.index_select(0, index));
  return out;
}

// Mean of every loss term over a whole split (no gradient), in chunks. Each rank of `group` takes
// its rows of every chunk with the noise the whole chunk would draw (NoiseRows), so the means
// equal a single process's up to rounding.
Terms split_loss(torch_modules::M2VAE& model, const std::vector<torch::Tensor>& x, uint64_t seed, ProcessGroup& group) {
  torch::NoGradGuard no_grad;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const int64_t N = x[0].size(0), chunk = 4096;
  Terms sums;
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

// The loss terms' names, "total" first: the columns of metrics.csv (the same in every epoch).
std::vector<std::string> loss_terms(torch_modules::M2VAE& model, const std::vector<torch::Tensor>& x_test) {
  std::vector<std::string> terms{"total"};
  ProcessGroup single;
  const auto few = rows(x_test, torch::arange(std::min<int64_t>(2, x_test[0].size(0))));
  for (const auto& [k, _] : split_loss(model, few, 0, single))
    if (k != "total") terms.push_back(k);
  return terms;
}

[[noreturn]] void throw_bad_loss(double total, const Terms& terms, int64_t epoch, int64_t batch,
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

// --resume: the model, Adam and the generator of the checkpoint picked, which must hold a model
// of `options` and a config that differs only in the resume keys.
void resume_pretraining(RunSession& session, const PretrainConfig& cfg, const torch_modules::M2VAEOptions& options,
                        Pretraining& p) {
  const ResumeCheckpoint picked =
      session.pick_checkpoint([](const std::string& b, const std::string& n) { VaeCheckpoint::from_bytes(b, n); });
  auto ck = VaeCheckpoint::from_bytes(picked.bytes, picked.path);
  if (vae_options_to_yaml(ck.options()) != vae_options_to_yaml(options))
    throw Error(fmt::format(
        "{}: --resume with a different model: the checkpoint holds\n{}\nthe "
        "config asks for\n{}",
        session.path(RunFile::kCheckpoint), vae_options_to_yaml(ck.options()), vae_options_to_yaml(options)));
  session.check_resumed_config(picked, ck.config_yaml(), cfg.resolved_yaml);
  p.model = ck.make_model();
  p.optimizer = std::make_unique<torch::optim::Adam>(p.model->parameters(), torch::optim::AdamOptions(cfg.train.lr()));
  ck.restore_optimizer(*p.optimizer);
  ck.restore_generator(p.gen);
  p.epoch = ck.epoch();
  fmt::print(stderr, "{}pretrain: resuming {} at epoch {}\n", session.group().tag(), session.path(RunFile::kCheckpoint),
             p.epoch);
}

// One epoch over a fresh permutation of the training rows; the sums of every loss term over its
// rows (all ranks'). Distributed: each rank takes its rows [lo, hi) of every global batch, with
// the noise the whole batch draws, and the gradients are summed so that every rank steps alike.
Terms train_epoch(Pretraining& p, const std::vector<torch::Tensor>& x_train, const std::vector<std::string>& terms,
                  const PretrainConfig& cfg, RunSession& session) {
  ProcessGroup& group = session.group();
  const int W = group.world_size();
  const int64_t N = x_train[0].size(0), B = cfg.train.batch_size();
  const std::string ckpt_path = session.path(RunFile::kCheckpoint);
  auto perm = torch::randperm(N, p.gen);  // the same on every rank: one generator, one seed
  Terms sums;
  for (int64_t b = 0; b < N; b += B) {
    const int64_t e = std::min(N, b + B);
    // A rank without rows draws the batch's noise on one row whose gradient counts zero.
    const auto [lo, hi] = shard_rows(e - b, group.rank(), W);
    const int64_t n = hi - lo;
    auto loss = p.model->loss(rows(x_train, n > 0 ? perm.slice(0, b + lo, b + hi) : perm.slice(0, b, b + 1)), p.gen,
                              {n > 0 ? lo : 0, e - b});
    const double total = loss.total.item<double>();
    Terms values;
    for (const auto& [k, v] : loss.terms) values[k] = v.item<double>();
    p.optimizer->zero_grad();
    if (!group.distributed()) {
      if (!std::isfinite(total)) throw_bad_loss(total, values, p.epoch + 1, b / B, ckpt_path);
      loss.total.backward();
    } else {
      // Σ over ranks of (n / |batch|) ∇loss_rank = ∇ of the global batch's mean loss.
      const double share = static_cast<double>(n) / static_cast<double>(e - b);
      (loss.total * share).backward();
      auto reduced = gradients(p.model);
      auto global_loss = torch::tensor({n > 0 ? static_cast<float>(total * share) : 0.0f});
      reduced.push_back(global_loss);
      group.allreduce_sum(reduced);  // every rank decides alike on the global batch's loss
      if (!std::isfinite(global_loss.item<double>()))
        throw_bad_loss(global_loss.item<double>(), values, p.epoch + 1, b / B, ckpt_path);
    }
    p.optimizer->step();
    if (cfg.distributed.check_parameters())
      group.check_equal(p.model->parameters(),
                        fmt::format("the parameters after epoch {}, batch {}", p.epoch + 1, b / B));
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
  return sums;
}

// train.max_seconds: whether to stop after this epoch; the main rank's clock decides for every rank.
bool out_of_time(RunSession& session, const PretrainConfig& cfg, int64_t epoch) {
  if (cfg.train.max_seconds() <= 0) return false;
  auto stop = torch::tensor(
      {session.is_main() && session.unit_seconds() > cfg.train.max_seconds() && epoch < cfg.train.epochs() ? 1 : 0},
      torch::kInt);
  session.group().broadcast({stop});
  if (stop.item<int>() != 0 && session.is_main())
    fmt::print(stderr, "pretrain: train.max_seconds = {} reached after epoch {}\n", cfg.train.max_seconds(), epoch);
  return stop.item<int>() != 0;
}

// latent.png (every subset encoder's test means, coloured by class, its coherence in the title)
// and loss.png (every loss term, train and test, against the epochs of all of metrics.csv: a
// resumed run's too).
void plot_pretraining(RunSession& session, const PretrainConfig& cfg, torch_modules::M2VAE& model,
                      const data::Dataset& test, const VaeEvaluation& ev, const std::vector<std::string>& terms) {
  std::vector<ScatterPanel> panels;
  for (const auto& name : model->subset_names())
    panels.push_back({fmt::format("q(z|{}) test means: coherence {:.3f}", name, ev.coherence.at(name)),
                      ev.test_means.at(name).slice(1, 0, std::min<int64_t>(2, cfg.model.latent_dim())), test.labels,
                      "z[0] (mean)", "z[1] (mean)"});
  if (cfg.model.latent_dim() >= 2) plot_scatter_panels(panels, session.path(RunFile::kLatentPlot));
  const auto metrics = read_csv_columns(session.path(RunFile::kMetrics));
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
                   "epoch", session.path(RunFile::kLossPlot), 420, 280, 3);
}

// The trained model measured (docs/design.md#m2vae-metrics): plots, summary.json and the table on stderr.
void finish_pretraining(RunSession& session, const PretrainConfig& cfg, Pretraining& p, const data::Dataset& train,
                        const data::Dataset& test, const std::vector<std::string>& terms) {
  auto ev = evaluate_vae(p.model, train, test, cfg.train.elbo_samples(), cfg.seed + 7);
  plot_pretraining(session, cfg, p.model, test, ev, terms);
  nlohmann::json summary;
  summary["test_elbo"] = ev.test_elbo;
  summary["coherence_accuracy"] = ev.coherence;
  summary["cross_reconstruction_mse"] = ev.cross_reconstruction_mse;
  summary["epochs"] = p.epoch;
  const double seconds = session.seconds();
  summary["seconds"] = seconds;
  summary["dataset"] = cfg.data.dataset;
  summary["fusion"] = enum_name(cfg.model.fusion());
  summary["weighting"] = enum_name(cfg.model.weighting());
  summary["threads"] = cfg.threads;
  summary["processes"] = session.group().world_size();
  summary["seed"] = cfg.seed;
  summary["train_samples"] = train.size();
  summary["test_samples"] = test.size();
  session.write_summary(summary);
  std::string table = "subset            test ELBO   coherence\n";
  for (const auto& name : p.model->subset_names())
    table += fmt::format("{:<16} {:>10.4f}   {:>9.4f}\n", name, ev.test_elbo[name], ev.coherence[name]);
  fmt::print(stderr, "pretrain: done in {} ({} epochs); {}\n{}", format_duration(seconds), p.epoch,
             session.options().out_dir(), table);
}

// The data set's files as inputs of the run (run.json).
std::vector<RunInput> data_inputs(const DataConfig& d) {
  std::vector<RunInput> inputs;
  if (!d.dir.empty())
    for (const char* split : {data::kTrainFile, data::kTestFile})
      inputs.push_back({std::string("data/") + split, (fs::path(d.dir) / split).string()});
  return inputs;
}

}  // namespace

const std::vector<std::string>& pretrain_resume_keys() {
  static const std::vector<std::string> keys{"threads", "train.epochs", "train.max_seconds", "train.checkpoint_every",
                                             "distributed."};
  return keys;
}

void run_pretrain(const PretrainConfig& cfg, const std::string& out_dir, const RunFolderOptions& folder) {
  RunSession session(RunSessionOptions("pretrain", out_dir)
                         .folder(folder)
                         .threads(cfg.threads)
                         .distributed(cfg.distributed)
                         .resume_keys(pretrain_resume_keys())
                         .unit("epoch")
                         .total(cfg.train.epochs())
                         .item("samples"));
  auto [train, test] = load_pretrain_data(cfg.data);
  const auto options = make_vae_options(cfg, train);
  torch::manual_seed(cfg.seed);
  Pretraining p{torch_modules::M2VAE(options), nullptr, at::make_generator<at::CPUGeneratorImpl>(cfg.seed)};
  p.optimizer = std::make_unique<torch::optim::Adam>(p.model->parameters(), torch::optim::AdamOptions(cfg.train.lr()));
  if (session.resuming()) resume_pretraining(session, cfg, options, p);
  // Every rank starts from rank 0's parameters (the same seed already gives them; this makes sure).
  session.group().broadcast(p.model->parameters());
  const auto x_train = model_inputs(p.model, train), x_test = model_inputs(p.model, test);
  const auto terms = loss_terms(p.model, x_test);
  session.commit(data_inputs(cfg.data), cfg.resolved_yaml, csv_header(epoch_row(terms, 0, 0, 0, {}, {})), p.epoch);
  fmt::print(stderr, "{}pretrain: {} on {} ({} train / {} test samples), subsets {}, {} threads{}\n",
             session.group().tag(), enum_name(cfg.model.fusion()), cfg.data.dataset, train.size(), test.size(),
             fmt::join(p.model->subset_names(), " "), cfg.threads,
             session.group().distributed()
                 ? fmt::format(", {} processes (each its share of every batch)", session.group().world_size())
                 : "");
  const int64_t N = train.size();
  const auto save = [&] {
    if (session.is_main())
      save_vae_checkpoint(session.path(RunFile::kCheckpoint), p.model, *p.optimizer, p.gen, p.epoch, cfg.resolved_yaml);
  };
  session.begin_units();
  while (p.epoch < cfg.train.epochs()) {
    p.model->train();
    const auto epoch_start = std::chrono::steady_clock::now();
    auto sums = train_epoch(p, x_train, terms, cfg, session);
    ++p.epoch;
    const double seconds = seconds_since(epoch_start);
    p.model->eval();
    const auto test_loss =
        split_loss(p.model, x_test, cfg.seed * 1000003u + static_cast<uint64_t>(p.epoch), session.group());
    for (auto& [k, v] : sums) v /= static_cast<double>(N);
    const CsvRow row = epoch_row(terms, p.epoch, seconds, N / seconds, sums, test_loss);
    session.log(row);
    session.progress(p.epoch, N, {{"loss", sums["total"]}, {"test", test_loss.at("total")}});
    session.end_unit(p.epoch, p.epoch % cfg.train.checkpoint_every() == 0 || p.epoch == cfg.train.epochs(), save);
    if (out_of_time(session, cfg, p.epoch)) {
      save();
      break;
    }
  }
  if (!session.is_main()) {  // only the main rank writes the run folder
    fmt::print(stderr, "{}pretrain: done ({} epochs); rank 0 writes {}\n", session.group().tag(), p.epoch, out_dir);
    return;
  }
  finish_pretraining(session, cfg, p, train, test, terms);
}

}  // namespace m2as::trainers
