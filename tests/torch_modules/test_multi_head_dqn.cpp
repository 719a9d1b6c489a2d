// Tests of torch_modules/src/multi_head_dqn.cpp, the M-headed DQN of docs/design.md#dqn: sizes, head
// routing under both dispatches, gradients of unused heads, seeded initialisation, the sorted
// forward and written-out backward of the fused DQN update, flat parameter buffers, the
// equivariant architecture (sizes, slot permutations, refusals).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "m2as/torch_modules/flat_parameters.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "torch_util.h"

using namespace m2as;
using m2as::testing::generator;
using m2as::testing::same;
using m2as::testing::snapshot;

namespace {
class MultiHeadDQNTest : public m2as::testing::OneThread {};
}  // namespace

TEST_F(MultiHeadDQNTest, ShapesAndParameterCountOfTheBenchmarkNetwork) {
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  // Trunk 12·128+128 + 128·128+128; three heads 128·64+64 + 64·5+5.
  EXPECT_EQ(n, (12 * 128 + 128 + 128 * 128 + 128) + 3 * (128 * 64 + 64 + 64 * 5 + 5));
  auto s = torch::randn({7, 12});
  EXPECT_EQ(net->forward(s, torch::tensor({0, 1, 2, 0, 1, 2, 2}, torch::kLong)).sizes(), (std::vector<int64_t>{7, 5}));
  EXPECT_EQ(net->forward_all(s).sizes(), (std::vector<int64_t>{7, 3, 5}));
  EXPECT_EQ(net->forward(torch::zeros({0, 12}), torch::zeros({0}, torch::kLong)).sizes(), (std::vector<int64_t>{0, 5}));
}

TEST_F(MultiHeadDQNTest, EachRowGoesThroughTheHeadOfItsModality) {
  for (auto dispatch : {torch_modules::HeadDispatch::kSelect, torch_modules::HeadDispatch::kGather}) {
    torch::manual_seed(1);
    torch_modules::MultiHeadDQN net(
        torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({9, 7}).head_hidden({6}).dispatch(dispatch));
    auto s = torch::randn({10, 5});
    auto head = torch::tensor({2, 0, 0, 1, 2, 2, 1, 0, 2, 1}, torch::kLong);
    auto q = net->forward(s, head);
    auto all = net->forward_all(s);
    for (int64_t b = 0; b < 10; ++b) {
      const int64_t m = head[b].item<int64_t>();
      auto one = net->head_forward(m, net->features(s.narrow(0, b, 1)));
      EXPECT_TRUE(torch::allclose(q[b], all[b][m], 1e-6, 1e-6)) << "row " << b;
      EXPECT_TRUE(torch::allclose(q[b], one[0], 1e-6, 1e-6)) << "row " << b;
    }
  }
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(5, 4, 3));
  EXPECT_THROW(net->forward(torch::randn({2, 5}), torch::tensor({0, 3}, torch::kLong)), c10::Error);
}

TEST_F(MultiHeadDQNTest, AHeadWithoutRowsGetsNoGradient) {
  torch::manual_seed(2);
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({8}).head_hidden({6}));
  net->forward(torch::randn({6, 5}), torch::tensor({0, 1, 0, 1, 1, 0}, torch::kLong)).sum().backward();
  for (const auto& p : net->named_parameters()) {
    const bool used = p.key().rfind("head2", 0) != 0;
    const bool has = p.value().grad().defined() && p.value().grad().abs().sum().item<double>() > 0;
    EXPECT_EQ(has, used) << p.key();
  }
}

TEST_F(MultiHeadDQNTest, ResetParametersIsFixedByTheGeneratorAndUsesLinearsBounds) {
  torch_modules::MultiHeadDQN a(torch_modules::MultiHeadDQNOptions(12, 5, 3)),
      b(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  a->reset_parameters(generator(42));
  b->reset_parameters(generator(42));
  EXPECT_TRUE(same(snapshot(a), snapshot(b)));
  auto w = a->trunk()->ptr(0)->as<torch::nn::Linear>()->weight;
  EXPECT_LE(w.abs().max().item<double>(), 1 / std::sqrt(12.0));
  EXPECT_GT(w.abs().max().item<double>(), 0.9 / std::sqrt(12.0));
}

// forward_sorted / backward_sorted against forward() and autograd, for nets with and without
// hidden layers; head 1 has no rows.
TEST_F(MultiHeadDQNTest, SortedForwardEqualsForwardAndTheWrittenOutBackwardEqualsAutograd) {
  struct Shape {
    std::vector<int64_t> trunk, head;
  };
  for (const auto& shape : {Shape{{9, 7}, {6}}, Shape{{9}, {}}, Shape{{}, {6, 5}}}) {
    torch_modules::MultiHeadDQN net(
        torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden(shape.trunk).head_hidden(shape.head));
    net->reset_parameters(generator(3));
    auto gen = generator(4);
    auto state = at::randn({12, 5}, gen);
    const std::vector<int64_t> counts{5, 0, 7};
    auto head = torch::cat({torch::zeros({5}, torch::kLong), torch::full({7}, 2, torch::kLong)});
    auto grad_q = at::randn({12, 4}, gen);

    auto q = net->forward(state, head);
    (q * grad_q).sum().backward();
    std::vector<torch::Tensor> autograd;
    for (const auto& p : net->parameters())  // head 1 gets none
      autograd.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));

    torch_modules::MultiHeadDQNTape tape;
    auto q_sorted = net->forward_sorted(state, counts, &tape);
    EXPECT_FALSE(q_sorted.requires_grad());
    EXPECT_TRUE(torch::allclose(q_sorted, q.detach(), 1e-6, 1e-6));
    for (auto& p : net->parameters()) p.mutable_grad() = torch::full_like(p, 123.0);  // must be overwritten
    net->backward_sorted(tape, grad_q);
    const auto params = net->parameters();
    const auto named = net->named_parameters();
    for (size_t i = 0; i < params.size(); ++i) {
      const auto& name = named[i].key();
      EXPECT_TRUE(torch::allclose(params[i].grad(), autograd[i], 1e-5, 1e-6)) << name;
      if (name.rfind("head1.", 0) == 0) EXPECT_EQ(params[i].grad().abs().max().item<float>(), 0.0f) << name;
    }
  }
}

TEST_F(MultiHeadDQNTest, FlatParametersAreViewsThatSurviveLoadAndZeroGrad) {
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({9}).head_hidden({6}));
  const auto before = snapshot(net);
  torch_modules::FlatParameters flat(net->parameters());
  EXPECT_TRUE(same(snapshot(net), before));  // flattening keeps the values
  EXPECT_EQ(flat.values().numel(), (5 * 9 + 9) + 3 * (9 * 6 + 6 + 6 * 4 + 4));
  EXPECT_FALSE(flat.ensure());
  {
    torch::NoGradGuard no_grad;
    flat.values().add_(1.0f);  // the module sees writes to the buffer …
    flat.grads().fill_(2.0f);
  }
  for (size_t i = 0; i < before.size(); ++i) {
    EXPECT_TRUE(torch::equal(net->parameters()[i], before[i] + 1.0f)) << i;
    EXPECT_EQ(net->parameters()[i].grad().min().item<float>(), 2.0f) << i;
  }
  // … until Module::load() replaces the storages; ensure() then takes the loaded values in.
  torch_modules::MultiHeadDQN other(torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({9}).head_hidden({6}));
  torch::serialize::OutputArchive out;
  other->save(out);
  std::stringstream stream;
  out.save_to(stream);
  torch::serialize::InputArchive in;
  in.load_from(stream);
  net->load(in);
  EXPECT_TRUE(flat.ensure());
  EXPECT_TRUE(same(snapshot(net), snapshot(other)));
  EXPECT_TRUE(torch::equal(flat.values().narrow(0, flat.offset(1), 9), other->parameters()[1]));
  net->zero_grad(/*set_to_none=*/true);
  EXPECT_TRUE(flat.ensure());
  EXPECT_EQ(flat.grads().abs().max().item<float>(), 0.0f);
  EXPECT_FALSE(flat.ensure());
}

// ---- the equivariant architecture (docs/design.md#equivariant-dqn) ----

namespace {

// I = 4 slots of (μ ∈ R², D, visits ∈ R³): S = 4 · 6 = 24.
torch_modules::MultiHeadDQNOptions equivariant_options() {
  return torch_modules::MultiHeadDQNOptions(24, 5, 3)
      .trunk_hidden({16, 8})
      .head_hidden({6})
      .architecture(torch_modules::DQNArchitecture::kEquivariant)
      .candidate_blocks({2, 1, 3});
}

// Slot i of row b takes what slot perm[b][i] held, in every block of `widths`.
torch::Tensor permute_slots(const torch::Tensor& state, const torch::Tensor& perm, const std::vector<int64_t>& widths) {
  auto out = state.clone();
  const int64_t I = perm.size(1);
  for (int64_t b = 0; b < state.size(0); ++b) {
    int64_t offset = 0;
    for (int64_t w : widths) {
      for (int64_t i = 0; i < I; ++i)
        out[b].narrow(0, offset + i * w, w).copy_(state[b].narrow(0, offset + perm[b][i].item<int64_t>() * w, w));
      offset += I * w;
    }
  }
  return out;
}

}  // namespace

TEST_F(MultiHeadDQNTest, EquivariantParameterCountAndShapes) {
  torch_modules::MultiHeadDQN net(equivariant_options());
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  // Per-slot trunk 6·16+16 + 16·8+8, NOP token 8, three heads on [φ_i, mean, max] (24): 24·6+6 + 6·1+1.
  EXPECT_EQ(n, (6 * 16 + 16 + 16 * 8 + 8) + 8 + 3 * (24 * 6 + 6 + 6 * 1 + 1));
  auto s = torch::randn({7, 24});
  EXPECT_EQ(net->forward(s, torch::tensor({0, 1, 2, 0, 1, 2, 2}, torch::kLong)).sizes(), (std::vector<int64_t>{7, 5}));
  EXPECT_EQ(net->forward_all(s).sizes(), (std::vector<int64_t>{7, 3, 5}));
  EXPECT_EQ(net->forward(torch::zeros({0, 24}), torch::zeros({0}, torch::kLong)).sizes(), (std::vector<int64_t>{0, 5}));
  // Blocks that do not tile the state, and the fused update's passes, are refused.
  EXPECT_THROW(torch_modules::MultiHeadDQN(equivariant_options().candidate_blocks({2, 1})), c10::Error);
  EXPECT_THROW(torch_modules::MultiHeadDQN(equivariant_options().candidate_blocks({})), c10::Error);
  EXPECT_THROW(net->forward_sorted(s, {7, 0, 0}), c10::Error);
}

TEST_F(MultiHeadDQNTest, EquivariantQValuesPermuteWithTheSlotsAndNopDoesNotMove) {
  auto gen = generator(8);
  const std::vector<int64_t> widths{2, 1, 3};
  auto state = at::randn({32, 24}, gen);
  auto perm = torch::stack([&] {
    std::vector<torch::Tensor> rows;
    for (int b = 0; b < 32; ++b) rows.push_back(at::randperm(4, gen, torch::kLong));
    return rows;
  }());
  auto head = at::randint(3, {32}, gen, torch::kLong);
  auto permuted = permute_slots(state, perm, widths);
  torch::NoGradGuard no_grad;
  for (auto dispatch : {torch_modules::HeadDispatch::kSelect, torch_modules::HeadDispatch::kGather}) {
    torch_modules::MultiHeadDQN net(equivariant_options().dispatch(dispatch));
    net->reset_parameters(generator(9));
    auto q = net->forward(state, head), qp = net->forward(permuted, head);
    // The slot means are summed in another order: equal up to rounding.
    EXPECT_TRUE(torch::allclose(qp.narrow(1, 0, 4), q.narrow(1, 0, 4).gather(1, perm), 1e-5, 1e-6));
    EXPECT_TRUE(torch::allclose(qp.select(1, 4), q.select(1, 4), 1e-5, 1e-6));
    EXPECT_FALSE(torch::allclose(q.narrow(1, 0, 4), q.narrow(1, 0, 4).gather(1, perm), 1e-3, 1e-3));
    // Each row goes through its own head.
    auto all = net->forward_all(state);
    EXPECT_TRUE(torch::allclose(q, all.gather(1, head.view({-1, 1, 1}).expand({-1, 1, 5})).squeeze(1), 1e-6, 1e-6));
  }
  // The concat network of the same sizes does not have the symmetry: the test can fail.
  torch_modules::MultiHeadDQN concat(
      torch_modules::MultiHeadDQNOptions(24, 5, 3).trunk_hidden({16, 8}).head_hidden({6}));
  concat->reset_parameters(generator(9));
  auto q = concat->forward(state, head), qp = concat->forward(permuted, head);
  EXPECT_FALSE(torch::allclose(qp.narrow(1, 0, 4), q.narrow(1, 0, 4).gather(1, perm), 1e-3, 1e-3));
}

// The reward head (docs/design.md#reward-head): each action gets two outputs (R̂, Ĉ), Q is their
// sum under both dispatches, both parts permute with the slots, and only the equivariant network
// has the option.
TEST_F(MultiHeadDQNTest, TheRewardHeadsTwoPartsAddUpToQAndPermuteWithTheSlots) {
  auto gen = generator(11);
  const std::vector<int64_t> widths{2, 1, 3};
  auto state = at::randn({16, 24}, gen);
  auto head = at::randint(3, {16}, gen, torch::kLong);
  auto perm = torch::stack([&] {
    std::vector<torch::Tensor> rows;
    for (int b = 0; b < 16; ++b) rows.push_back(at::randperm(4, gen, torch::kLong));
    return rows;
  }());
  torch::NoGradGuard no_grad;
  for (auto dispatch : {torch_modules::HeadDispatch::kSelect, torch_modules::HeadDispatch::kGather}) {
    torch_modules::MultiHeadDQN net(equivariant_options().reward_head(true).dispatch(dispatch));
    net->reset_parameters(generator(12));
    EXPECT_EQ(net->head(0)->ptr(1)->as<torch::nn::Linear>()->weight.size(0), 2);  // R̂ and Ĉ per action
    auto parts = net->forward_parts(state, head);
    ASSERT_EQ(parts.sizes(), (std::vector<int64_t>{16, 5, 2}));
    auto q = net->forward(state, head);
    EXPECT_TRUE(torch::allclose(q, parts.sum(2), 1e-6, 1e-6));
    EXPECT_FALSE(torch::allclose(parts.select(2, 0), parts.select(2, 1), 1e-3, 1e-3));  // two different outputs
    auto pp = net->forward_parts(permute_slots(state, perm, widths), head);
    for (int64_t p = 0; p < 2; ++p) {
      EXPECT_TRUE(torch::allclose(pp.select(2, p).narrow(1, 0, 4), parts.select(2, p).narrow(1, 0, 4).gather(1, perm),
                                  1e-5, 1e-6));
      EXPECT_TRUE(torch::allclose(pp.select(2, p).select(1, 4), parts.select(2, p).select(1, 4), 1e-5, 1e-6));
    }
  }
  // Without the option forward_parts is Q itself, one part.
  torch_modules::MultiHeadDQN plain(equivariant_options());
  EXPECT_TRUE(torch::allclose(plain->forward_parts(state, head).squeeze(2), plain->forward(state, head), 1e-6, 1e-6));
  EXPECT_THROW(
      torch_modules::MultiHeadDQN(torch_modules::MultiHeadDQNOptions(24, 5, 3).trunk_hidden({16}).reward_head(true)),
      c10::Error);
}

// The set layer (docs/design.md#set-layer): a last, pairwise block of legs L_ij read by one message-passing layer.
// Q permutes with the slots when the legs are permuted as P L Pᵀ, depends on the legs, and its parameters are counted.
TEST_F(MultiHeadDQNTest, TheSetLayerKeepsTheSymmetryAndReadsTheLegs) {
  // I = 4 slots of (μ ∈ R², D) and a 4 × 4 leg matrix: S = 4 · 3 + 16 = 28.
  auto options = [] {
    return torch_modules::MultiHeadDQNOptions(28, 5, 3)
        .trunk_hidden({16, 8})
        .head_hidden({6})
        .architecture(torch_modules::DQNArchitecture::kEquivariant)
        .candidate_blocks({2, 1, 4})
        .pairwise(true);
  };
  torch_modules::MultiHeadDQN net(options());
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  // Trunk on the 3 per-slot values 3·16+16 + 16·8+8, NOP 8, set layer U, V 8·8 each + w, b 8, heads on 4·8 = 32.
  EXPECT_EQ(n, (3 * 16 + 16 + 16 * 8 + 8) + 8 + (2 * 64 + 2 * 8) + 3 * (32 * 6 + 6 + 6 * 1 + 1));
  EXPECT_EQ(net->slot_width(), 3);
  net->reset_parameters(generator(13));
  auto gen = generator(14);
  const int64_t B = 16;
  auto state = at::randn({B, 28}, gen);
  auto head = at::randint(3, {B}, gen, torch::kLong);
  std::vector<torch::Tensor> rows;
  for (int64_t b = 0; b < B; ++b) rows.push_back(at::randperm(4, gen, torch::kLong));
  auto perm = torch::stack(rows);
  auto permuted = permute_slots(state.narrow(1, 0, 12), perm, {2, 1});
  auto legs = state.narrow(1, 12, 16).view({B, 4, 4});
  std::vector<torch::Tensor> plp;
  for (int64_t b = 0; b < B; ++b) plp.push_back(legs[b].index_select(0, perm[b]).index_select(1, perm[b]).flatten());
  permuted = torch::cat({permuted, torch::stack(plp)}, 1);
  torch::NoGradGuard no_grad;
  auto q = net->forward(state, head), qp = net->forward(permuted, head);
  EXPECT_TRUE(torch::allclose(qp.narrow(1, 0, 4), q.narrow(1, 0, 4).gather(1, perm), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(qp.select(1, 4), q.select(1, 4), 1e-5, 1e-6));
  // Permuting the slots but not the legs breaks it: the legs are read as pairs, not as per-slot features.
  auto wrong = torch::cat({permuted.narrow(1, 0, 12), state.narrow(1, 12, 16)}, 1);
  EXPECT_FALSE(
      torch::allclose(net->forward(wrong, head).narrow(1, 0, 4), q.narrow(1, 0, 4).gather(1, perm), 1e-3, 1e-3));
  // The head input is [φ_i, m_i, mean φ, max φ]; NOP's message is the mean of the slots'.
  auto f = net->features(state);
  EXPECT_EQ(f.sizes(), (std::vector<int64_t>{B, 5, 32}));
  EXPECT_TRUE(torch::allclose(f.select(1, 4).narrow(1, 8, 8), f.narrow(1, 0, 4).narrow(2, 8, 8).mean(1), 1e-5, 1e-6));
  // Refused: a pairwise block of the wrong width, and the option on the concat network.
  EXPECT_THROW(torch_modules::MultiHeadDQN(options().state_dim(24).candidate_blocks({2, 1, 3})), c10::Error);
  EXPECT_THROW(torch_modules::MultiHeadDQN(torch_modules::MultiHeadDQNOptions(28, 5, 3).pairwise(true)), c10::Error);
}
