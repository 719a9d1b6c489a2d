// Tests of trainers/vae/src/vae_export.cpp: the TorchScript export of the M²VAE equals the C++ module for every
// fusion and loads in Python with the same outputs.
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/torch_modules/m2vae.h"
#include "m2as/trainers/vae/vae_export.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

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
  if (!fs::exists(m2as::testing::kPython)) GTEST_SKIP() << "no " << m2as::testing::kPython;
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
  const auto out = m2as::testing::run_python_check(
      dir,
      "m = torch.jit.load(sys.argv[1])\n"
      "r = torch.load(sys.argv[2])\n"
      "mu, logvar = m.encode_a_c(r['a'], r['c'])\n"
      "ok = torch.allclose(mu, r['mu'], atol=1e-6) and torch.allclose(logvar, r['logvar'], atol=1e-6)\n"
      "ok = ok and torch.allclose(m.decode_b(r['z']), r['decoded_b'], atol=1e-6)\n"
      "print('subsets', m.subset_names())\n"
      "print('OK' if ok else 'MISMATCH')\n",
      {path, (dir / "ref.pt").string()});
  if (out == "no torch\n") GTEST_SKIP() << "Debian's python3-torch is not installed";
  EXPECT_NE(out.find("OK"), std::string::npos) << out;
  EXPECT_NE(out.find("'a_b_c'"), std::string::npos) << out;
  fs::remove_all(dir);
}
