// The M-headed DQN of docs/design.md#dqn: shared trunk, one head per modality.
#include "m2as/torch_modules/multi_head_dqn.h"

#include "m2as/torch_modules/mlp.h"

#include <cmath>
#include <numeric>
#include <string>

namespace m2as {
template <>
const EnumNames<torch_modules::HeadDispatch>& enum_names<torch_modules::HeadDispatch>() {
  static const EnumNames<torch_modules::HeadDispatch> n{{torch_modules::HeadDispatch::kSelect, "select"},
                                                        {torch_modules::HeadDispatch::kGather, "gather"}};
  return n;
}
template <>
const EnumNames<torch_modules::DQNArchitecture>& enum_names<torch_modules::DQNArchitecture>() {
  static const EnumNames<torch_modules::DQNArchitecture> n{
      {torch_modules::DQNArchitecture::kConcat, "concat"},
      {torch_modules::DQNArchitecture::kEquivariant, "equivariant"}};
  return n;
}
}  // namespace m2as

namespace m2as::torch_modules {

MultiHeadDQNImpl::MultiHeadDQNImpl(MultiHeadDQNOptions options) : options_(std::move(options)) {
  TORCH_CHECK(options_.state_dim() > 0, "MultiHeadDQN: state_dim must be positive");
  TORCH_CHECK(options_.num_actions() > 0, "MultiHeadDQN: num_actions must be positive");
  TORCH_CHECK(options_.num_heads() > 0, "MultiHeadDQN: num_heads must be positive");
  for (int64_t h : options_.trunk_hidden()) TORCH_CHECK(h > 0, "MultiHeadDQN: trunk_hidden sizes must be positive");
  for (int64_t h : options_.head_hidden()) TORCH_CHECK(h > 0, "MultiHeadDQN: head_hidden sizes must be positive");
  if (equivariant()) {
    const auto& blocks = options_.candidate_blocks();
    const int64_t I = options_.num_actions() - 1;
    for (int64_t w : blocks) TORCH_CHECK(w > 0, "MultiHeadDQN: candidate_blocks widths must be positive");
    const int64_t width = std::accumulate(blocks.begin(), blocks.end(), int64_t{0});
    TORCH_CHECK(I > 0 && !blocks.empty() && width * I == options_.state_dim(),
                "MultiHeadDQN: the equivariant architecture needs candidate_blocks whose widths times the ", I,
                " candidates add up to state_dim ", options_.state_dim());
    TORCH_CHECK(!options_.pairwise() || (blocks.size() > 1 && blocks.back() == I),
                "MultiHeadDQN: pairwise needs a last candidate block of width I = ", I, " after the per-slot ones");
    trunk_ = register_module("trunk", make_mlp(slot_width(), options_.trunk_hidden(), 0));
    const int64_t H = trunk_out();
    nop_ = register_parameter("nop", torch::zeros({H}));
    if (options_.pairwise()) {
      set_self_ = register_parameter("set_self", torch::zeros({H, H}));
      set_other_ = register_parameter("set_other", torch::zeros({H, H}));
      set_leg_ = register_parameter("set_leg", torch::zeros({H}));
      set_bias_ = register_parameter("set_bias", torch::zeros({H}));
      torch::NoGradGuard no_grad;  // as a Linear layer on [φ_i, φ_j, L_ij] (fan-in 2H + 1) initialises itself
      const double bound = 1.0 / std::sqrt(static_cast<double>(2 * H + 1));
      for (auto* p : {&set_self_, &set_other_, &set_leg_, &set_bias_}) p->uniform_(-bound, bound);
    }
    const int64_t head_in = (options_.pairwise() ? 4 : 3) * H;
    for (int64_t m = 0; m < options_.num_heads(); ++m)
      heads_.push_back(
          register_module("head" + std::to_string(m), make_mlp(head_in, options_.head_hidden(), outputs_per_action())));
    return;
  }
  TORCH_CHECK(!options_.reward_head(), "MultiHeadDQN: reward_head needs the equivariant architecture");
  TORCH_CHECK(!options_.pairwise(), "MultiHeadDQN: pairwise needs the equivariant architecture");
  trunk_ = register_module("trunk", make_mlp(options_.state_dim(), options_.trunk_hidden(), 0));
  for (int64_t m = 0; m < options_.num_heads(); ++m)
    heads_.push_back(register_module("head" + std::to_string(m),
                                     make_mlp(trunk_out(), options_.head_hidden(), options_.num_actions())));
}

int64_t MultiHeadDQNImpl::slot_width() const {
  const auto& b = options_.candidate_blocks();
  return std::accumulate(b.begin(), b.end() - (options_.pairwise() ? 1 : 0), int64_t{0});
}

int64_t MultiHeadDQNImpl::trunk_out() const {
  if (!options_.trunk_hidden().empty()) return options_.trunk_hidden().back();
  if (!equivariant()) return options_.state_dim();
  return slot_width();
}

torch::Tensor MultiHeadDQNImpl::equivariant_features(const torch::Tensor& state) {
  // Mirrored op for op by the TorchScript export (trainers/rl/src/policy_export.cpp): 2-D Linear calls only.
  TORCH_CHECK(state.dim() == 2 && state.size(1) == options_.state_dim(), "MultiHeadDQN: state must be [B, ",
              options_.state_dim(), "], got ", state.sizes());
  const int64_t B = state.size(0), I = options_.num_actions() - 1, H = trunk_out();
  const auto& blocks = options_.candidate_blocks();
  const size_t per_slot = blocks.size() - (options_.pairwise() ? 1 : 0);
  std::vector<torch::Tensor> parts;
  int64_t offset = 0;
  for (size_t b = 0; b < per_slot; ++b) {
    parts.push_back(state.narrow(1, offset, I * blocks[b]).reshape({B, I, blocks[b]}));
    offset += I * blocks[b];
  }
  auto x = torch::cat(parts, 2).reshape({B * I, slot_width()});
  auto flat = mlp_forward(trunk_, x, /*activate_last=*/true);
  auto phi = flat.view({B, I, H});
  auto context = torch::cat({phi.mean(1), phi.amax(1)}, 1);
  auto tokens = torch::cat({phi, nop_.view({1, 1, H}).expand({B, 1, H})}, 1);
  if (options_.pairwise()) {  // the set layer: e_ij = ReLU(U φ_i + b + V φ_j + w L_ij), m_i = mean_j e_ij
    auto legs = state.narrow(1, offset, I * I).reshape({B, I, I, 1});
    auto self = at::addmm(set_bias_, flat, set_self_.t()).view({B, I, 1, H});
    auto other = at::mm(flat, set_other_.t()).view({B, 1, I, H});
    auto message = torch::relu(self + other + legs * set_leg_.view({1, 1, 1, H})).mean(2);
    auto messages = torch::cat({message, message.mean(1, /*keepdim=*/true)}, 1);
    tokens = torch::cat({tokens, messages}, 2);
  }
  return torch::cat({tokens, context.unsqueeze(1).expand({B, I + 1, 2 * H})}, 2);
}

torch::Tensor MultiHeadDQNImpl::features(const torch::Tensor& state) {
  if (equivariant()) return equivariant_features(state);
  return mlp_forward(trunk_, state, /*activate_last=*/true);
}

torch::Tensor MultiHeadDQNImpl::head_parts(int64_t m, const torch::Tensor& features) {
  if (!equivariant()) return mlp_forward(heads_[m], features, /*activate_last=*/false).unsqueeze(2);
  const int64_t n = features.size(0), A = options_.num_actions();
  return mlp_forward(heads_[m], features.reshape({n * A, features.size(2)}), /*activate_last=*/false)
      .view({n, A, outputs_per_action()});
}

torch::Tensor MultiHeadDQNImpl::head_forward(int64_t m, const torch::Tensor& features) {
  auto parts = head_parts(m, features);
  return options_.reward_head() ? parts.sum(2) : parts.squeeze(2);  // Q = R̂ + Ĉ, mirrored by the export
}

torch::Tensor MultiHeadDQNImpl::forward_parts(const torch::Tensor& state, const torch::Tensor& head) {
  const int64_t M = options_.num_heads(), A = options_.num_actions(), P = outputs_per_action();
  TORCH_CHECK(head.dim() == 1 && head.size(0) == state.size(0) && head.scalar_type() == torch::kLong,
              "MultiHeadDQN: head must be int64 [B] with B = state.size(0) = ", state.size(0), ", got ",
              head.scalar_type(), " ", head.sizes());
  auto h = features(state);
  if (options_.dispatch() == HeadDispatch::kGather) {
    std::vector<torch::Tensor> all;
    for (int64_t m = 0; m < M; ++m) all.push_back(head_parts(m, h));
    return torch::stack(all, 1).gather(1, head.view({-1, 1, 1, 1}).expand({-1, 1, A, P})).squeeze(1);
  }
  // kSelect: sort the rows by head so every head's rows are one contiguous slice.
  auto order = std::get<1>(torch::sort(head, /*stable=*/c10::optional<bool>(true), /*dim=*/0,
                                       /*descending=*/false));
  auto counts = torch::bincount(head, {}, M);
  TORCH_CHECK(counts.size(0) == M, "MultiHeadDQN: a head index is >= num_heads = ", M);
  const auto c = counts.accessor<int64_t, 1>();
  auto sorted = h.index_select(0, order);
  std::vector<torch::Tensor> parts;
  for (int64_t m = 0, start = 0; m < M; start += c[m], ++m)
    if (c[m] > 0) parts.push_back(head_parts(m, sorted.narrow(0, start, c[m])));
  if (parts.empty()) return torch::zeros({0, A, P}, h.options());
  auto q = parts.size() == 1 ? parts[0] : torch::cat(parts, 0);
  return torch::zeros_like(q).index_copy(0, order, q);
}

torch::Tensor MultiHeadDQNImpl::forward_all(const torch::Tensor& state) {
  auto h = features(state);
  std::vector<torch::Tensor> q;
  for (int64_t m = 0; m < options_.num_heads(); ++m) q.push_back(head_forward(m, h));
  return torch::stack(q, 1);
}

torch::Tensor MultiHeadDQNImpl::forward(const torch::Tensor& state, const torch::Tensor& head) {
  auto parts = forward_parts(state, head);
  return options_.reward_head() ? parts.sum(2) : parts.squeeze(2);
}

namespace {

torch::nn::LinearImpl* layer(const torch::nn::ModuleList& layers, size_t i) {
  return layers->ptr(i)->as<torch::nn::Linear>();
}

torch::Tensor& defined_grad(const torch::Tensor& p) {
  if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
  return p.mutable_grad();
}

}  // namespace

torch::Tensor MultiHeadDQNImpl::forward_sorted(const torch::Tensor& state, const std::vector<int64_t>& counts,
                                               MultiHeadDQNTape* tape) {
  TORCH_CHECK(!equivariant(), "MultiHeadDQN: forward_sorted is for the concat architecture only");
  torch::NoGradGuard no_grad;
  const int64_t M = options_.num_heads(), A = options_.num_actions(), B = state.size(0);
  TORCH_CHECK(static_cast<int64_t>(counts.size()) == M, "MultiHeadDQN: forward_sorted needs one count per head");
  TORCH_CHECK(std::accumulate(counts.begin(), counts.end(), int64_t{0}) == B,
              "MultiHeadDQN: the head counts must add up to the batch size ", B);
  if (tape) {
    tape->trunk.clear();
    tape->heads.assign(M, {});
    tape->counts = counts;
  }
  // F::linear on a matrix is addmm(b, x, Wᵀ); the same call keeps the values of forward().
  auto x = state;
  for (size_t l = 0; l < trunk_->size(); ++l) {
    if (tape) tape->trunk.push_back(x);
    auto lin = layer(trunk_, l);
    x = at::addmm(lin->bias, x, lin->weight.t()).relu_();
  }
  if (tape) tape->trunk.push_back(x);
  auto q = torch::empty({B, A}, x.options());
  for (int64_t m = 0, start = 0; m < M; start += counts[m], ++m) {
    if (counts[m] == 0) continue;
    auto h = x.narrow(0, start, counts[m]);
    const auto& layers = heads_[m];
    for (size_t l = 0; l < layers->size(); ++l) {
      if (tape) tape->heads[m].push_back(h);
      auto lin = layer(layers, l);
      if (l + 1 < layers->size()) {
        h = at::addmm(lin->bias, h, lin->weight.t()).relu_();
      } else {
        auto out = q.narrow(0, start, counts[m]);
        at::addmm_out(out, lin->bias, h, lin->weight.t());
      }
    }
  }
  return q;
}

void MultiHeadDQNImpl::backward_sorted(const MultiHeadDQNTape& tape, const torch::Tensor& grad_q) {
  TORCH_CHECK(!equivariant(), "MultiHeadDQN: backward_sorted is for the concat architecture only");
  torch::NoGradGuard no_grad;
  const int64_t M = options_.num_heads();
  TORCH_CHECK(static_cast<int64_t>(tape.counts.size()) == M && tape.trunk.size() == trunk_->size() + 1,
              "MultiHeadDQN: backward_sorted needs the tape of a forward_sorted pass");
  const auto& features = tape.trunk.back();
  TORCH_CHECK(grad_q.dim() == 2 && grad_q.size(0) == features.size(0) && grad_q.size(1) == options_.num_actions(),
              "MultiHeadDQN: grad_q must be [B, A] of the taped batch");
  // For y = x Wᵀ + b: dW = gᵀ x, db = Σ_rows g, dx = g W; through a ReLU the gradient passes
  // where its output is positive (threshold_backward, as autograd does).
  auto linear_backward = [](torch::nn::LinearImpl* lin, const torch::Tensor& g, const torch::Tensor& x) {
    at::mm_out(defined_grad(lin->weight), g.t(), x);
    at::sum_out(defined_grad(lin->bias), g, {0});
  };
  auto d_features = torch::empty_like(features);
  for (int64_t m = 0, start = 0; m < M; start += tape.counts[m], ++m) {
    const auto& layers = heads_[m];
    if (tape.counts[m] == 0) {
      for (size_t l = 0; l < layers->size(); ++l) {
        defined_grad(layer(layers, l)->weight).zero_();
        defined_grad(layer(layers, l)->bias).zero_();
      }
      continue;
    }
    auto g = grad_q.narrow(0, start, tape.counts[m]);
    for (size_t l = layers->size(); l-- > 0;) {
      auto lin = layer(layers, l);
      const auto& x = tape.heads[m][l];
      linear_backward(lin, g, x);
      if (l > 0) {
        g = at::threshold_backward(at::mm(g, lin->weight), x, 0);
      } else {
        auto out = d_features.narrow(0, start, tape.counts[m]);
        at::mm_out(out, g, lin->weight);
      }
    }
  }
  if (trunk_->size() == 0) return;
  auto g = at::threshold_backward(d_features, features, 0);
  for (size_t l = trunk_->size(); l-- > 0;) {
    auto lin = layer(trunk_, l);
    const auto& x = tape.trunk[l];
    linear_backward(lin, g, x);
    if (l > 0) g = at::threshold_backward(at::mm(g, lin->weight), x, 0);
  }
}

void MultiHeadDQNImpl::reset_parameters(at::Generator gen) {
  torch::NoGradGuard no_grad;
  auto redraw = [&](const torch::nn::ModuleList& layers) {
    for (size_t i = 0; i < layers->size(); ++i) {
      auto linear = layers->ptr(i)->as<torch::nn::Linear>();
      const double bound = 1.0 / std::sqrt(static_cast<double>(linear->weight.size(1)));
      linear->weight.uniform_(-bound, bound, gen);
      linear->bias.uniform_(-bound, bound, gen);
    }
  };
  redraw(trunk_);
  for (const auto& head : heads_) redraw(head);
  if (nop_.defined())
    nop_.uniform_(-1.0 / std::sqrt(static_cast<double>(nop_.size(0))),
                  1.0 / std::sqrt(static_cast<double>(nop_.size(0))), gen);
  if (set_self_.defined()) {  // one Linear layer on [φ_i, φ_j, L_ij]: fan-in 2H + 1
    const double bound = 1.0 / std::sqrt(static_cast<double>(2 * set_self_.size(0) + 1));
    for (auto* p : {&set_self_, &set_other_, &set_leg_, &set_bias_}) p->uniform_(-bound, bound, gen);
  }
}

void copy_parameters(const MultiHeadDQN& from, MultiHeadDQN& to) {
  torch::NoGradGuard no_grad;
  auto src = from->parameters(), dst = to->parameters();
  TORCH_CHECK(src.size() == dst.size(), "copy_parameters: the networks differ in architecture");
  for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
}

}  // namespace m2as::torch_modules
