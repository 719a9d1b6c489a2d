// Tests of trainers/: configs, checkpoints, pretraining (resume, NaN, convergence), export.
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/data/mog.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/export.h"
#include "m2as/trainers/pretrain.h"
#include "m2as/trainers/report.h"
#include "m2as/trainers/vae_evaluation.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;

using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

namespace {

// A small, fast mog pretraining config.
Config small_mog(const std::string& extra = "") {
  return Config::parse(
      "seed: 3\nthreads: 1\n"
      "data: {dataset: mog, samples: 6000, test_fraction: 0.05}\n"
      "model: {trunk_hidden: [64], fusion_hidden: [32], decoder_hidden: [64]}\n"
      "train: {epochs: 2, batch_size: 128}\n"
      "eval: {elbo_samples: 1}\n" +
          extra,
      "small_mog.yaml");
}

// summary.json's number at section.key (NaN when it is null).
double json_number(const std::string& json, const std::string& section, const std::string& key) {
  const auto v = nlohmann::json::parse(json).at(section).at(key);
  return v.is_null() ? NAN : v.get<double>();
}

}  // namespace

TEST(Config, UnknownKeyIsNamedWithTheFile) {
  auto c = Config::parse("train: {epohcs: 3}\n", "configs/x.yaml");
  auto msg = error_of([&] { read_pretrain_config(c); });
  EXPECT_NE(msg.find("configs/x.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'train.epohcs'"), std::string::npos) << msg;
}

TEST(Config, WrongTypeAndOutOfRangeNameTheKey) {
  auto c1 = Config::parse("train: {epochs: many}\n", "a.yaml");
  auto m1 = error_of([&] { read_pretrain_config(c1); });
  EXPECT_NE(m1.find("key 'train.epochs': expected a positive integer, got 'many'"), std::string::npos) << m1;
  auto c2 = Config::parse("train: {batch_size: -3}\n", "a.yaml");
  auto m2 = error_of([&] { read_pretrain_config(c2); });
  EXPECT_NE(m2.find("key 'train.batch_size': expected a positive integer, got '-3'"), std::string::npos) << m2;
  auto c3 = Config::parse("model: {fusion: sum}\n", "a.yaml");
  auto m3 = error_of([&] { read_pretrain_config(c3); });
  EXPECT_NE(m3.find("key 'model.fusion': expected one of m2vae, poe, mopoe, got 'sum'"), std::string::npos) << m3;
  auto c4 = Config::parse("model: {trunk_hidden: [64, x]}\n", "a.yaml");
  EXPECT_NE(error_of([&] { read_pretrain_config(c4); }).find("model.trunk_hidden"), std::string::npos);
  auto c5 = Config::parse("data: {test_fraction: 0.9}\n", "a.yaml");
  EXPECT_NE(error_of([&] { read_pretrain_config(c5); }).find("data.test_fraction"), std::string::npos);
}

TEST(Config, OverridesSetNestedKeysAndAreChecked) {
  auto c = small_mog();
  c.apply_override("train.epochs=7");
  c.apply_override("model.likelihood.a=bernoulli");
  auto p = read_pretrain_config(c);
  EXPECT_EQ(p.train.epochs(), 7);
  EXPECT_EQ(p.likelihood.at("a"), torch_modules::Likelihood::kBernoulli);
  EXPECT_NE(p.resolved_yaml.find("epochs: 7"), std::string::npos);
  EXPECT_NE(p.resolved_yaml.find("alpha: 0.01"), std::string::npos);  // defaults filled in
  auto bad = small_mog();
  EXPECT_NE(error_of([&] { bad.apply_override("train.epochs"); }).find("expected key=value"), std::string::npos);
  auto typo = small_mog();
  typo.apply_override("train.lr_decay=0.5");
  EXPECT_NE(error_of([&] { read_pretrain_config(typo); }).find("'train.lr_decay'"), std::string::npos);
}

TEST(Config, MissingOrBrokenFileIsNamed) {
  EXPECT_NE(error_of([] { Config::load("/nonexistent/m2as.yaml"); }).find("/nonexistent/m2as.yaml"), std::string::npos);
  auto dir = fresh_dir("cfg");
  std::ofstream(dir / "bad.yaml") << "train: [1, 2\n";
  auto msg = error_of([&] { Config::load((dir / "bad.yaml").string()); });
  EXPECT_NE(msg.find("bad.yaml: not valid YAML"), std::string::npos) << msg;
}

TEST(Checkpoint, RoundTripIsExact) {
  auto dir = fresh_dir("ckpt");
  torch::manual_seed(1);
  torch_modules::M2VAE model(torch_modules::M2VAEOptions({{"a", 3, torch_modules::Likelihood::kBernoulli}, {"b", 2}})
                                 .trunk_hidden({5})
                                 .fusion_hidden({4})
                                 .decoder_hidden({6})
                                 .fusion(torch_modules::Fusion::kMoPoE)
                                 .alpha(0.02));
  torch::optim::Adam opt(model->parameters(), 1e-3);
  auto loss = model->loss({torch::rand({4, 3}), torch::rand({4, 2})}, at::make_generator<at::CPUGeneratorImpl>(1));
  loss.total.backward();
  opt.step();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(42);
  at::randn({3}, gen);
  const auto path = (dir / "checkpoint.pt").string();
  save_vae_checkpoint(path, model, opt, gen, 5, "seed: 1\n");
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  auto ck = VaeCheckpoint::read(path);
  EXPECT_EQ(ck.epoch(), 5);
  EXPECT_EQ(ck.config_yaml(), "seed: 1\n");
  EXPECT_EQ(vae_options_to_yaml(ck.options()), vae_options_to_yaml(model->options()));
  auto restored = ck.make_model();
  auto a = model->named_parameters(), b = restored->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value(), b[p.key()])) << p.key();
  auto gen2 = at::make_generator<at::CPUGeneratorImpl>(0);
  ck.restore_generator(gen2);
  EXPECT_TRUE(torch::equal(at::randn({4}, gen), at::randn({4}, gen2)));
  torch::optim::Adam opt2(restored->parameters(), 1e-3);
  ck.restore_optimizer(opt2);
  // The step counts and moments came back: one more identical step gives identical weights.
  for (auto* o : {&opt, &opt2}) {
    o->zero_grad();
  }
  auto x = std::vector<torch::Tensor>{torch::rand({4, 3}), torch::rand({4, 2})};
  model->loss(x, at::make_generator<at::CPUGeneratorImpl>(9)).total.backward();
  restored->loss(x, at::make_generator<at::CPUGeneratorImpl>(9)).total.backward();
  opt.step();
  opt2.step();
  for (const auto& p : model->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), restored->named_parameters()[p.key()])) << p.key();
}

TEST(Checkpoint, CorruptMissingOrForeignFilesAreNamed) {
  auto dir = fresh_dir("ckpt_bad");
  const auto missing = (dir / "none.pt").string();
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(missing); }).find("none.pt: no such checkpoint"), std::string::npos);
  const auto garbage = (dir / "garbage.pt").string();
  std::ofstream(garbage) << "this is not a checkpoint";
  auto msg = error_of([&] { VaeCheckpoint::read(garbage); });
  EXPECT_NE(msg.find("garbage.pt: not a readable m2as checkpoint"), std::string::npos) << msg;
  // A truncated real checkpoint.
  torch::manual_seed(1);
  torch_modules::M2VAE model(
      torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({4}).fusion_hidden({4}).decoder_hidden({4}));
  torch::optim::Adam opt(model->parameters());
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  const auto good = (dir / "good.pt").string();
  save_vae_checkpoint(good, model, opt, gen, 1, "");
  auto bytes = read_text(good);
  const auto cut = (dir / "cut.pt").string();
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(cut); }).find("cut.pt"), std::string::npos);
  // A TorchScript file or another archive is not an M²VAE checkpoint.
  torch::serialize::OutputArchive other;
  other.write("x", torch::ones({2}));
  const auto foreign = (dir / "foreign.pt").string();
  other.save_to(foreign);
  EXPECT_NE(error_of([&] { VaeCheckpoint::read(foreign); }).find("foreign.pt"), std::string::npos);
}

TEST(Pretrain, ResumeGivesTheSameNumbersAsAnUninterruptedRun) {
  auto dir = fresh_dir("resume");
  auto full_cfg = small_mog();
  run_pretrain(read_pretrain_config(full_cfg), (dir / "full").string(), false);

  auto first = small_mog("");
  first.apply_override("train.epochs=1");
  run_pretrain(read_pretrain_config(first), (dir / "split").string(), false);
  auto second = small_mog();
  run_pretrain(read_pretrain_config(second), (dir / "split").string(), /*resume=*/true);

  auto a = VaeCheckpoint::read((dir / "full" / "checkpoint.pt").string());
  auto b = VaeCheckpoint::read((dir / "split" / "checkpoint.pt").string());
  EXPECT_EQ(a.epoch(), 2);
  EXPECT_EQ(b.epoch(), 2);
  auto ma = a.make_model(), mb = b.make_model();
  for (const auto& p : ma->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), mb->named_parameters()[p.key()])) << p.key();
  // The metrics rows (without the timing columns) agree too.
  auto strip = [](const std::string& csv) {
    std::stringstream in(csv), out;
    std::string line;
    while (std::getline(in, line)) {
      std::stringstream fields(line);
      std::string f;
      int i = 0;
      while (std::getline(fields, f, ',')) {
        if (i != 1 && i != 2) out << f << ',';
        ++i;
      }
      out << '\n';
    }
    return out.str();
  };
  const auto ca = strip(read_text(dir / "full" / "metrics.csv"));
  EXPECT_EQ(ca, strip(read_text(dir / "split" / "metrics.csv")));
  EXPECT_EQ(std::count(ca.begin(), ca.end(), '\n'), 3);  // header + 2 epochs
  EXPECT_NE(read_text(dir / "full" / "summary.json").find("\"coherence_accuracy\""), std::string::npos);
  for (const char* f : {"config.yaml", "metrics.csv", "summary.json", "checkpoint.pt", "latent.png", "loss.png"})
    EXPECT_TRUE(fs::exists(dir / "full" / f)) << f;
  fs::remove_all(dir);
}

TEST(Pretrain, ResumeWithAnotherModelIsRefused) {
  auto dir = fresh_dir("resume_other");
  auto c = small_mog();
  c.apply_override("train.epochs=1");
  run_pretrain(read_pretrain_config(c), dir.string(), false);
  auto other = small_mog();
  other.apply_override("model.latent_dim=3");
  auto msg = error_of([&] { run_pretrain(read_pretrain_config(other), dir.string(), true); });
  EXPECT_NE(msg.find("--resume with a different model"), std::string::npos) << msg;
  fs::remove_all(dir);
}

TEST(Pretrain, NonFiniteLossStopsAndKeepsTheLastGoodCheckpoint) {
  auto dir = fresh_dir("nan");
  auto c = small_mog();
  c.apply_override("train.epochs=1");
  const auto run = dir / "run";
  run_pretrain(read_pretrain_config(c), run.string(), false);
  const auto good = read_text(run / "checkpoint.pt");
  // Data whose squared error overflows float32: the loss becomes inf in the next epoch.
  auto [train, test] = data::make_mog(data::MogOptions().samples(400).test_fraction(0.1));
  train.inputs["a"] = train.inputs["a"] * 1e30;
  fs::create_directories(dir / "bad");
  data::save_dataset(train, (dir / "bad" / "train.pt").string());
  data::save_dataset(test, (dir / "bad" / "test.pt").string());
  auto bad = small_mog();
  bad.apply_override("data.dir=" + (dir / "bad").string());
  auto msg = error_of([&] { run_pretrain(read_pretrain_config(bad), run.string(), true); });
  EXPECT_NE(msg.find("the loss is not finite"), std::string::npos) << msg;
  EXPECT_NE(msg.find("checkpoint.pt is kept"), std::string::npos) << msg;
  EXPECT_NE(msg.find("at epoch 2, batch 0"), std::string::npos) << msg;
  EXPECT_EQ(read_text(run / "checkpoint.pt"), good);
  fs::remove_all(dir);
}

// The acceptance figures of the `mog` default (issue 2) on a smaller, faster config.
TEST(PretrainConvergence, MogCrossesTheCoherenceFigures) {
  auto dir = fresh_dir("mog");
  auto c = Config::parse(
      "seed: 1\nthreads: 1\n"
      "data: {dataset: mog, samples: 30000, test_fraction: 0.05}\n"
      "model: {trunk_hidden: [128], fusion_hidden: [64], decoder_hidden: [128]}\n"
      "train: {epochs: 15}\neval: {elbo_samples: 1}\n",
      "mog_small.yaml");
  run_pretrain(read_pretrain_config(c), dir.string(), false);
  const auto summary = read_text(dir / "summary.json");
  EXPECT_GE(json_number(summary, "coherence_accuracy", "a_b"), 0.97) << summary;
  EXPECT_GE(json_number(summary, "coherence_accuracy", "a"), 0.85) << summary;
  EXPECT_GE(json_number(summary, "coherence_accuracy", "b"), 0.65) << summary;
  // The ambiguous classes bound the unimodal encoders (0 and 9 coincide in a; 5,6,7 and 8,0 in b).
  EXPECT_LE(json_number(summary, "coherence_accuracy", "a"), 0.93) << summary;
  EXPECT_LE(json_number(summary, "coherence_accuracy", "b"), 0.75) << summary;
  EXPECT_LT(json_number(summary, "test_elbo", "a_b"), 0.0);
  fs::remove_all(dir);
}

TEST(NaiveBayes, SeparatesTwoGaussiansAndKnowsItsPriors) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  auto X = torch::cat({at::randn({300, 2}, gen) * 0.2, at::randn({100, 2}, gen) * 0.2 + 3.0});
  auto y = torch::cat({torch::zeros({300}, torch::kLong), torch::ones({100}, torch::kLong)});
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(X, y, 3);
  EXPECT_DOUBLE_EQ(gnb.accuracy(X, y), 1.0);
  EXPECT_NEAR(gnb.means()[1][0].item<double>(), 3.0, 0.1);
  // Midway between the clusters the 3:1 prior decides.
  auto p = gnb.predict_proba(torch::tensor({{1.5, 1.5}}));
  EXPECT_GT(p[0][0].item<double>(), p[0][1].item<double>());
  EXPECT_EQ(p[0][2].item<double>(), 0.0);  // class 2 never seen
  EXPECT_NEAR(p.sum().item<double>(), 1.0, 1e-9);
}

namespace {

torch_modules::M2VAE small_model(torch_modules::Fusion fusion) {
  torch::manual_seed(11);
  return torch_modules::M2VAE(
      torch_modules::M2VAEOptions({{"a", 3}, {"b", 2, torch_modules::Likelihood::kBernoulli}, {"c", 4}})
          .trunk_hidden({6, 5})
          .fusion_hidden({4})
          .decoder_hidden({5, 6})
          .fusion(fusion));
}

}  // namespace

TEST(Export, TorchScriptEqualsTheCppModuleForEveryFusion) {
  auto dir = fresh_dir("export");
  for (auto fusion :
       {torch_modules::Fusion::kSubsetEncoders, torch_modules::Fusion::kPoE, torch_modules::Fusion::kMoPoE}) {
    auto model = small_model(fusion);
    model->eval();
    const auto path = (dir / "m2vae.pt").string();
    export_vae(model, path);
    auto loaded = torch::jit::load(path);
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> x{torch::rand({5, 3}), torch::rand({5, 2}), torch::rand({5, 4})};
    for (size_t i = 0; i < model->subsets().size(); ++i) {
      std::vector<c10::IValue> args;
      for (int m : torch_modules::subset_members(model->subsets()[i])) args.push_back(x[m]);
      auto out = loaded.get_method("encode_" + model->subset_names()[i])(args).toTuple();
      auto q = model->encode(model->subsets()[i], x);
      EXPECT_TRUE(torch::equal(out->elements()[0].toTensor(), q.mu)) << model->subset_names()[i];
      EXPECT_TRUE(torch::equal(out->elements()[1].toTensor(), q.logvar)) << model->subset_names()[i];
    }
    auto z = torch::randn({5, 2});
    for (int64_t m = 0; m < 3; ++m) {
      auto out = loaded.get_method("decode_" + model->modality_names()[m])({z}).toTensor();
      EXPECT_TRUE(torch::equal(out, model->decode(m, z)));
    }
    auto names = loaded.get_method("subset_names")({}).toList();
    EXPECT_EQ(names.size(), 7u);
    EXPECT_EQ(loaded.get_method("latent_dim")({}).toInt(), 2);
  }
  fs::remove_all(dir);
}

TEST(Export, PythonTorchJitLoadGivesTheSameOutputs) {
  if (std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian's python3-torch is not installed";
  auto dir = fresh_dir("export_py");
  auto model = small_model(torch_modules::Fusion::kSubsetEncoders);
  const auto path = (dir / "m2vae.pt").string();
  export_vae(model, path);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> x{torch::rand({4, 3}), torch::rand({4, 2}), torch::rand({4, 4})};
  auto q = model->encode(0b101, x);
  auto z = torch::randn({4, 2});
  c10::Dict<std::string, at::Tensor> ref;
  ref.insert("a", x[0]);
  ref.insert("c", x[2]);
  ref.insert("mu", q.mu);
  ref.insert("logvar", q.logvar);
  ref.insert("z", z);
  ref.insert("decoded_b", model->decode(1, z));
  auto bytes = torch::pickle_save(c10::IValue(ref));
  std::ofstream((dir / "ref.pt").string(), std::ios::binary).write(bytes.data(), bytes.size());
  std::ofstream(dir / "check.py")
      << "import sys, torch\n"
         "m = torch.jit.load(sys.argv[1])\n"
         "r = torch.load(sys.argv[2])\n"
         "mu, logvar = m.encode_a_c(r['a'], r['c'])\n"
         "ok = torch.allclose(mu, r['mu'], atol=1e-6) and torch.allclose(logvar, r['logvar'], atol=1e-6)\n"
         "ok = ok and torch.allclose(m.decode_b(r['z']), r['decoded_b'], atol=1e-6)\n"
         "print('subsets', m.subset_names())\n"
         "print('OK' if ok else 'MISMATCH')\n";
  const auto cmd = "/usr/bin/python3 " + (dir / "check.py").string() + " " + path + " " + (dir / "ref.pt").string() +
                   " > " + (dir / "out.txt").string() + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << read_text(dir / "out.txt");
  const auto out = read_text(dir / "out.txt");
  EXPECT_NE(out.find("OK"), std::string::npos) << out;
  EXPECT_NE(out.find("'a_b_c'"), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST(Cli, BadConfigKeyExitsNonZeroNamingTheKeyAndWritesNothing) {
  auto dir = fresh_dir("cli");
  std::ofstream(dir / "bad.yaml") << "train: {epohcs: 3}\n";
  const auto out = dir / "run";
  const auto cmd = std::string(M2AS_CLI) + " pretrain --config " + (dir / "bad.yaml").string() + " --out " +
                   out.string() + " > " + (dir / "log.txt").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(rc, 0);
  const auto log = read_text(dir / "log.txt");
  EXPECT_NE(log.find("m2as: "), std::string::npos) << log;
  EXPECT_NE(log.find("'train.epohcs'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

TEST(Cli, CorruptCheckpointExportFailsCleanly) {
  auto dir = fresh_dir("cli_export");
  std::ofstream(dir / "checkpoint.pt") << "garbage";
  const auto cmd = std::string(M2AS_CLI) + " export vae --checkpoint " + (dir / "checkpoint.pt").string() + " --out " +
                   (dir / "m.pt").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_NE(read_text(dir / "log.txt").find("checkpoint.pt: not a readable m2as checkpoint"), std::string::npos)
      << read_text(dir / "log.txt");
  EXPECT_FALSE(fs::exists(dir / "m.pt"));
  fs::remove_all(dir);
}

TEST(Resume, MetricsRowsAfterTheCheckpointAreDropped) {
  auto dir = fresh_dir("csv_rows");
  const auto path = (dir / "metrics.csv").string();
  std::ofstream(path) << "epoch,loss\n1,0.5\n2,0.4\n3,0.3\n4,0.2";  // 4: cut off by a crash
  keep_csv_rows_up_to(path, 2);
  EXPECT_EQ(read_text(path), "epoch,loss\n1,0.5\n2,0.4\n");
  keep_csv_rows_up_to((dir / "missing.csv").string(), 2);  // nothing to do
  EXPECT_FALSE(fs::exists(dir / "missing.csv"));
  fs::remove_all(dir);
}
