// Tests of trainers/rl/src/policy_export.cpp: the TorchScript export of the M-headed DQN equals the C++
// module (both dispatches, both architectures) and loads in Python with the same Q-values and actions.
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <utility>

#include "m2as/agents/policy.h"
#include "m2as/core/error.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "m2as/trainers/rl/policy_export.h"
#include "test_util.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
namespace fs = std::filesystem;
using m2as::testing::fresh_dir;
using m2as::testing::generator;
using m2as::testing::read_text;

namespace {
class PolicyExport : public m2as::testing::OneThread {};
}  // namespace

TEST_F(PolicyExport, TorchScriptEqualsTheCppModuleForBothDispatchesAndArchitectures) {
  auto dir = fresh_dir("export");
  using torch_modules::DQNArchitecture;
  using torch_modules::HeadDispatch;
  for (auto [dispatch, architecture, reward_head, pairwise] :
       {std::tuple{HeadDispatch::kSelect, DQNArchitecture::kConcat, false, false},
        std::tuple{HeadDispatch::kGather, DQNArchitecture::kConcat, false, false},
        std::tuple{HeadDispatch::kSelect, DQNArchitecture::kEquivariant, false, false},
        std::tuple{HeadDispatch::kGather, DQNArchitecture::kEquivariant, false, false},
        std::tuple{HeadDispatch::kSelect, DQNArchitecture::kEquivariant, true, false},
        std::tuple{HeadDispatch::kGather, DQNArchitecture::kEquivariant, true, false},
        std::tuple{HeadDispatch::kSelect, DQNArchitecture::kEquivariant, false, true},
        std::tuple{HeadDispatch::kGather, DQNArchitecture::kEquivariant, true, true}}) {
    SCOPED_TRACE(std::string(enum_name(architecture)) + (reward_head ? " with the reward head" : "") +
                 (pairwise ? " with the set layer" : ""));
    torch::manual_seed(21);
    const int64_t S = pairwise ? 24 : 12;
    // The equivariant net reads I = 4 slots of (μ ∈ R², D): blocks {2, 1}; with the set layer 4 slots of
    // (μ ∈ R¹, D) and their 4 × 4 legs: blocks {1, 1, 4}, S = 24.
    torch_modules::MultiHeadDQN net(
        torch_modules::MultiHeadDQNOptions(S, 5, 3)
            .dispatch(dispatch)
            .architecture(architecture)
            .candidate_blocks(pairwise ? std::vector<int64_t>{1, 1, 4} : std::vector<int64_t>{2, 1})
            .reward_head(reward_head)
            .pairwise(pairwise)
            .trunk_hidden({16, 8}));
    if (architecture == DQNArchitecture::kEquivariant) net->reset_parameters(generator(3));  // the NOP token too
    const auto path = (dir / "policy.pt").string();
    trainers::export_policy(net, path, {"camera", "lidar", "proximity"});
    auto loaded = torch::jit::load(path);
    torch::NoGradGuard no_grad;
    auto gen = generator(6);
    for (int64_t B : {1, 7, 64}) {
      auto state = at::randn({B, S}, gen);
      auto head = at::randint(3, {B}, gen, torch::kLong);
      auto mask = at::rand({B, 5}, gen) < 0.5;
      mask.select(1, 4).fill_(true);
      auto q = loaded.forward({state, head}).toTensor();
      EXPECT_TRUE(torch::equal(q, net->forward(state, head))) << B;
      EXPECT_TRUE(torch::equal(loaded.get_method("act")({state, head, mask}).toTensor(),
                               masked_argmax(net->forward(state, head), mask)))
          << B;
      EXPECT_TRUE(torch::equal(loaded.get_method("forward_all")({state}).toTensor(), net->forward_all(state)));
    }
    // All rows through one head, and an empty batch.
    auto state = at::randn({5, S}, gen);
    auto head = torch::full({5}, 2, torch::kLong);
    EXPECT_TRUE(torch::equal(loaded.forward({state, head}).toTensor(), net->forward(state, head)));
    EXPECT_EQ(loaded.forward({torch::zeros({0, S}), torch::zeros({0}, torch::kLong)}).toTensor().sizes(),
              (std::vector<int64_t>{0, 5}));
    EXPECT_EQ(loaded.get_method("num_heads")({}).toInt(), 3);
    EXPECT_EQ(loaded.get_method("state_dim")({}).toInt(), S);
    EXPECT_EQ(loaded.get_method("num_actions")({}).toInt(), 5);
    EXPECT_EQ(loaded.get_method("modality_names")({}).toList().get(1).toStringRef(), "lidar");
  }
  EXPECT_THROW(trainers::export_policy(torch_modules::MultiHeadDQN(torch_modules::MultiHeadDQNOptions(4, 2, 2)),
                                       (dir / "x.pt").string(), {"a"}),
               Error);
  fs::remove_all(dir);
}

TEST_F(PolicyExport, PythonTorchJitLoadGivesTheSameQValuesAndActions) {
  if (!fs::exists(m2as::testing::kPython)) GTEST_SKIP() << "no " << m2as::testing::kPython;
  auto dir = fresh_dir("export_py");
  torch::manual_seed(22);
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  const auto path = (dir / "policy.pt").string();
  trainers::export_policy(net, path);
  torch::NoGradGuard no_grad;
  auto gen = generator(7);
  auto state = at::randn({64, 12}, gen);
  auto head = at::randint(3, {64}, gen, torch::kLong);
  auto mask = at::rand({64, 5}, gen) < 0.5;
  mask.select(1, 4).fill_(true);
  auto q = net->forward(state, head);
  c10::Dict<std::string, at::Tensor> ref;
  ref.insert("state", state);
  ref.insert("modality", head);
  ref.insert("mask", mask);
  ref.insert("q", q);
  ref.insert("actions", masked_argmax(q, mask));
  auto bytes = torch::pickle_save(c10::IValue(ref));
  std::ofstream((dir / "ref.pt").string(), std::ios::binary).write(bytes.data(), bytes.size());
  const auto out = m2as::testing::run_python_check(dir,
                                                   "torch.set_num_threads(1)\n"
                                                   "m = torch.jit.load(sys.argv[1])\n"
                                                   "r = torch.load(sys.argv[2])\n"
                                                   "q = m(r['state'], r['modality'])\n"
                                                   "a = m.act(r['state'], r['modality'], r['mask'])\n"
                                                   "print('names', m.modality_names(), 'heads', m.num_heads())\n"
                                                   "ok = torch.equal(q, r['q']) and torch.equal(a, r['actions'])\n"
                                                   "print('OK' if ok else 'MISMATCH %g' % (q - r['q']).abs().max())\n",
                                                   {path, (dir / "ref.pt").string()});
  if (out == "no torch\n") GTEST_SKIP() << "Debian's python3-torch is not installed";
  EXPECT_NE(out.find("OK"), std::string::npos) << out;
  EXPECT_NE(out.find("'head2'"), std::string::npos) << out;
  fs::remove_all(dir);
}
