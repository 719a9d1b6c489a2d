// The DQN agent of docs/design.md#dqn: masked ε-greedy, Double-DQN targets, Huber, Adam, clipping, target.
#include "m2as/agents/dqn_agent.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "gradients.h"
#include "m2as/agents/joint_transitions.h"
#include "m2as/core/error.h"
#include "m2as/torch_modules/adam_state.h"

namespace m2as {
template <>
const EnumNames<agents::EpsilonDecay>& enum_names<agents::EpsilonDecay>() {
  static const EnumNames<agents::EpsilonDecay> n{{agents::EpsilonDecay::kLinear, "linear"},
                                                 {agents::EpsilonDecay::kExponential, "exponential"}};
  return n;
}
template <>
const EnumNames<agents::TargetUpdate>& enum_names<agents::TargetUpdate>() {
  static const EnumNames<agents::TargetUpdate> n{{agents::TargetUpdate::kHard, "hard"},
                                                 {agents::TargetUpdate::kPolyak, "polyak"}};
  return n;
}
}  // namespace m2as

namespace m2as::agents {
namespace {

// Architecture as a tensor, compared by load(): S, A, M, |trunk|, trunk…, head….
torch::Tensor architecture(const torch_modules::MultiHeadDQNOptions& o) {
  std::vector<int64_t> v{o.state_dim(), o.num_actions(), o.num_heads(), static_cast<int64_t>(o.trunk_hidden().size())};
  v.insert(v.end(), o.trunk_hidden().begin(), o.trunk_hidden().end());
  v.insert(v.end(), o.head_hidden().begin(), o.head_hidden().end());
  return torch::tensor(v, torch::kLong);
}

std::string describe_architecture(const torch::Tensor& a) {
  auto v = a.to(torch::kLong).contiguous();
  const int64_t* p = v.data_ptr<int64_t>();
  const int64_t n = v.numel();
  if (n < 4 || n < 4 + p[3]) return "an unreadable architecture";
  std::vector<int64_t> trunk(p + 4, p + 4 + p[3]), head(p + 4 + p[3], p + n);
  return fmt::format("state {}, actions {}, heads {}, trunk [{}], head [{}]", p[0], p[1], p[2], fmt::join(trunk, ", "),
                     fmt::join(head, ", "));
}

// The equivariant architecture as a tensor (1 [+ 1 reward head] [+ 2 set layer], candidate block widths…); undefined
// for concat, so that concat checkpoints keep their old form.
torch::Tensor network_kind(const torch_modules::MultiHeadDQNOptions& o) {
  if (o.architecture() == torch_modules::DQNArchitecture::kConcat) return {};
  std::vector<int64_t> v{1 + (o.reward_head() ? 1 : 0) + (o.pairwise() ? 2 : 0)};
  v.insert(v.end(), o.candidate_blocks().begin(), o.candidate_blocks().end());
  return torch::tensor(v, torch::kLong);
}

std::string describe_kind(const torch::Tensor& kind) {
  if (!kind.defined()) return "'concat'";
  auto v = kind.to(torch::kLong).contiguous();
  std::vector<int64_t> blocks(v.data_ptr<int64_t>() + 1, v.data_ptr<int64_t>() + v.numel());
  const int64_t code = v.numel() > 0 ? v.data_ptr<int64_t>()[0] - 1 : 0;
  return fmt::format("'equivariant'{}{} (candidate blocks [{}])", code & 1 ? " with the reward head" : "",
                     code & 2 ? " with the set layer" : "", fmt::join(blocks, ", "));
}

torch::Tensor read(torch::serialize::InputArchive& archive, const std::string& key) {
  torch::Tensor t;
  if (!archive.try_read(key, t)) throw Error("agent checkpoint: missing '" + key + "'");
  return t;
}

void check_batch(const Transitions& b, int64_t S, int64_t A) {
  const int64_t B = b.size();
  auto ok = [&](const torch::Tensor& t, std::vector<int64_t> sizes) {
    return t.defined() && t.sizes() == c10::IntArrayRef(sizes);
  };
  if (B == 0 || !ok(b.head, {B}) || !ok(b.action, {B}) || !ok(b.reward, {B}) || !ok(b.next_state, {B, S}) ||
      !ok(b.next_mask, {B, A}) || !ok(b.done, {B}) || !ok(b.state, {B, S}) ||
      (b.discount.defined() && !ok(b.discount, {B})) || b.head.scalar_type() != torch::kLong ||
      b.action.scalar_type() != torch::kLong || b.next_mask.scalar_type() != torch::kBool)
    throw Error(
        fmt::format("DQN update: the batch does not have the shapes of state {} and {} actions "
                    "(state [B, S], head / action int64 [B], next_mask bool [B, A], rest [B])",
                    S, A));
}

[[noreturn]] void throw_bad_loss(int64_t update, double loss) {
  throw Error(fmt::format("DQN update {}: the loss is {} (check rewards and states for NaN or inf); no step was taken",
                          update, loss));
}

[[noreturn]] void throw_bad_gradient(int64_t update, double norm) {
  throw Error(fmt::format("DQN update {}: the gradient norm is {}; no step was taken", update, norm));
}

// mean |td| and mean Q of the batch in one read, and the TD errors for the priorities.
void fill_statistics(DQNUpdate& out, const torch::Tensor& td, const torch::Tensor& q) {
  const auto stats = torch::stack({td.abs().mean(), q.mean()});
  const auto s = stats.accessor<float, 1>();
  out.mean_abs_td = s[0];
  out.mean_q = s[1];
  out.td_errors = td;
}

}  // namespace

double EpsilonSchedule::value(int64_t t) const {
  if (t >= steps()) return end();
  const double frac = static_cast<double>(std::max<int64_t>(t, 0)) / steps();
  if (decay() == EpsilonDecay::kLinear) return start() + (end() - start()) * frac;
  if (start() <= 0 || end() <= 0) return start();
  return start() * std::pow(end() / start(), frac);
}

DQNAgent::DQNAgent(DQNAgentOptions options)
    : options_(std::move(options)),
      online_(options_.network()),
      target_(options_.network()),
      gen_(at::make_generator<at::CPUGeneratorImpl>(options_.seed())) {
  const auto& o = options_;
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error("DQN agent: " + what);
  };
  require(o.gamma() >= 0 && o.gamma() <= 1, fmt::format("gamma must be in [0, 1], got {}", o.gamma()));
  require(o.lr() > 0, fmt::format("lr must be positive, got {}", o.lr()));
  require(o.batch_size() > 0, fmt::format("batch_size must be positive, got {}", o.batch_size()));
  require(o.target_update_every() > 0,
          fmt::format("target_update_every must be positive, got {}", o.target_update_every()));
  require(o.tau() > 0 && o.tau() <= 1, fmt::format("tau must be in (0, 1], got {}", o.tau()));
  require(o.huber_delta() > 0, fmt::format("huber_delta must be positive, got {}", o.huber_delta()));
  require(o.reward_head_weight() >= 0, fmt::format("reward_head_weight must be >= 0, got {}", o.reward_head_weight()));
  require(o.vdn_robots() >= 0, fmt::format("vdn_robots must be >= 0, got {}", o.vdn_robots()));
  require(o.vdn_robots() == 0 || !o.network().reward_head(),
          "value decomposition (vdn_robots) does not take the reward head (its targets are per robot)");
  online_->reset_parameters(gen_);
  sync_target();
  for (auto& p : target_->parameters()) p.set_requires_grad(false);
  optimizer_ = std::make_unique<torch::optim::Adam>(online_->parameters(), torch::optim::AdamOptions(o.lr()));
  fused_ =
      o.fused_update() && o.network().architecture() == torch_modules::DQNArchitecture::kConcat && o.vdn_robots() == 0;
  if (fused_) {
    online_flat_ = torch_modules::FlatParameters(online_->parameters());
    target_flat_ = torch_modules::FlatParameters(target_->parameters(), /*gradients=*/false);
    exp_avg_ = torch::zeros_like(online_flat_.values());
    exp_avg_sq_ = torch::zeros_like(online_flat_.values());
    adopt_optimizer_state();
  }
}

void DQNAgent::adopt_optimizer_state() {
  torch::NoGradGuard no_grad;
  const auto& params = online_flat_.parameters();
  adam_states_.clear();
  int64_t step = -1;
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& p = params[i];
    const auto key = c10::guts::to_string(p.unsafeGetTensorImpl());
    auto m = exp_avg_.narrow(0, online_flat_.offset(i), p.numel()).view(p.sizes());
    auto v = exp_avg_sq_.narrow(0, online_flat_.offset(i), p.numel()).view(p.sizes());
    auto found = optimizer_->state().find(key);
    int64_t s = 0;
    if (found == optimizer_->state().end()) {
      m.zero_();
      v.zero_();
    } else {
      auto& state = static_cast<torch::optim::AdamParamState&>(*found->second);
      if (state.max_exp_avg_sq().defined())
        throw Error("agent checkpoint: the optimizer state is AMSGrad's, which the DQN update does not use");
      m.copy_(state.exp_avg());
      v.copy_(state.exp_avg_sq());
      s = state.step();
    }
    if (step >= 0 && s != step)
      throw Error(fmt::format("agent checkpoint: Adam's step counts differ between parameters ({} and {})", step, s));
    step = s;
    auto state = std::make_unique<torch::optim::AdamParamState>();
    state->step(s);
    state->exp_avg(m);
    state->exp_avg_sq(v);
    adam_states_.push_back(state.get());
    optimizer_->state()[key] = std::move(state);
  }
}

torch::Tensor DQNAgent::act(const PolicyInput& input, double epsilon) {
  check_policy_input(input, options_.network().num_actions());
  const int64_t B = input.state.size(0);
  torch::NoGradGuard no_grad;
  if (epsilon <= 0) return masked_argmax(online_->forward(input.state, input.head), input.mask);
  auto random = uniform_valid_actions(input.mask, gen_);
  if (epsilon >= 1) return random;
  auto explore = at::rand({B}, gen_) < epsilon;
  auto greedy = masked_argmax(online_->forward(input.state, input.head), input.mask);
  return torch::where(explore, random, greedy);
}

torch::Tensor DQNAgent::act(const PolicyInput& input) {
  auto a = act(input, epsilon());
  decisions_ += input.state.size(0);
  return a;
}

torch::Tensor DQNAgent::greedy(const PolicyInput& input) { return act(input, 0.0); }

torch::Tensor DQNAgent::targets(const Transitions& b) {
  if (options_.vdn_robots() > 0) return team_targets(b);
  torch::NoGradGuard no_grad;
  return bootstrap_targets(b, target_->forward(b.next_state, b.head),
                           options_.double_dqn() ? online_->forward(b.next_state, b.head) : torch::Tensor());
}

torch::Tensor DQNAgent::bootstrap_targets(const Transitions& b, const torch::Tensor& q_target,
                                          const torch::Tensor& q_online) const {
  torch::Tensor next_value;
  if (q_online.defined()) {
    auto best = masked_argmax(q_online, b.next_mask);
    next_value = q_target.gather(1, best.unsqueeze(1)).squeeze(1);
  } else {
    next_value = q_target.masked_fill(b.next_mask.logical_not(), -std::numeric_limits<float>::infinity()).amax(1);
  }
  // A next state without a valid action is terminal: nothing to bootstrap from.
  auto live = b.next_mask.any(1).logical_and(b.done.to(torch::kBool).logical_not());
  next_value = torch::where(live, next_value, torch::zeros_like(next_value));
  auto discount = b.discount.defined() ? b.discount : torch::full_like(b.reward, options_.gamma());
  return b.reward + discount * next_value;
}

// VDN: the team rows as B · K robot rows (robot k of row b at b · K + k), their heads and actions (−1: not acting).
namespace {
struct TeamRows {
  torch::Tensor state, next_state, next_mask, head, action, acting;
};
TeamRows split_team(const Transitions& b, int64_t K, int64_t S, int64_t A, int64_t M) {
  const int64_t B = b.size();
  TeamRows r;
  r.state = b.state.reshape({B * K, S});
  r.next_state = b.next_state.reshape({B * K, S});
  r.next_mask = b.next_mask.reshape({B * K, A});
  const auto head = decode_team(b.head, K, M + 1), action = decode_team(b.action, K, A + 1);
  r.acting = (head >= 0).logical_and(action >= 0).to(torch::kFloat);  // [B, K]
  r.head = head.clamp_min(0).flatten();
  r.action = action.clamp_min(0).flatten();
  return r;
}
}  // namespace

torch::Tensor DQNAgent::team_q(const Transitions& b) {
  const auto& n = options_.network();
  const int64_t K = options_.vdn_robots();
  const auto r = split_team(b, K, n.state_dim(), n.num_actions(), n.num_heads());
  auto q = online_->forward(r.state, r.head).gather(1, r.action.unsqueeze(1)).view({b.size(), K});
  return (q * r.acting).sum(1);
}

torch::Tensor DQNAgent::team_targets(const Transitions& b) {
  torch::NoGradGuard no_grad;
  const auto& n = options_.network();
  const int64_t K = options_.vdn_robots(), B = b.size();
  const auto r = split_team(b, K, n.state_dim(), n.num_actions(), n.num_heads());
  // Each robot's bootstrap value max Q⁻(s'_k) as a 1-step target with reward 0 and discount 1 (0 where its next
  // state has no valid action or the episode ended), summed over the team and discounted once.
  Transitions robots;
  robots.next_mask = r.next_mask;
  robots.done = b.done.repeat_interleave(K);
  robots.reward = torch::zeros({B * K});
  robots.discount = torch::ones({B * K});
  const auto value = bootstrap_targets(robots, target_->forward(r.next_state, r.head),
                                       options_.double_dqn() ? online_->forward(r.next_state, r.head) : torch::Tensor())
                         .view({B, K})
                         .sum(1);
  const auto discount = b.discount.defined() ? b.discount : torch::full_like(b.reward, options_.gamma());
  return b.reward + discount * value;
}

DQNUpdate DQNAgent::update(const Transitions& batch, const torch::Tensor& weights) {
  const int64_t K = std::max<int64_t>(1, options_.vdn_robots());
  check_batch(batch, K * options_.network().state_dim(), K * options_.network().num_actions());
  if (weights.defined() && weights.sizes() != c10::IntArrayRef({batch.size()}))
    throw Error(fmt::format("DQN update: importance weights must be [{}], got [{}]", batch.size(),
                            fmt::join(weights.sizes(), ", ")));
  auto out = fused_ ? update_fused(batch, weights) : update_autograd(batch, weights);
  finish_update();
  return out;
}

DQNUpdate DQNAgent::update_autograd(const Transitions& batch, const torch::Tensor& weights) {
  auto y = targets(batch);
  const bool reward_head = options_.network().reward_head();
  torch::Tensor q, reward_loss;
  if (options_.vdn_robots() > 0) {
    q = team_q(batch);
  } else if (!reward_head) {
    q = online_->forward(batch.state, batch.head).gather(1, batch.action.unsqueeze(1)).squeeze(1);
  } else {  // Q = R̂ + Ĉ: TD moves Ĉ only, R̂ is regressed on every valid action's expected reward
    const int64_t B = batch.size(), A = options_.network().num_actions();
    const auto& r = batch.candidate_reward;
    const auto& valid = batch.candidate_valid;
    if (!r.defined() || !valid.defined() || r.sizes() != c10::IntArrayRef({B, A}) ||
        valid.sizes() != c10::IntArrayRef({B, A}) || valid.scalar_type() != torch::kBool)
      throw Error(fmt::format(
          "DQN update: the reward head needs candidate_reward float [{0}, {1}] and candidate_valid bool [{0}, {1}] "
          "in the batch (replay.candidate_rewards)",
          B, A));
    auto parts = online_->forward_parts(batch.state, batch.head);  // [B, A, 2]
    auto r_hat = parts.select(2, 0), c_hat = parts.select(2, 1);
    q = (r_hat.detach() + c_hat).gather(1, batch.action.unsqueeze(1)).squeeze(1);
    auto per_action = torch::huber_loss(r_hat, r.to(torch::kFloat), at::Reduction::None, options_.huber_delta());
    auto v = valid.to(torch::kFloat);
    auto per_row = (per_action * v).sum(1) / v.sum(1).clamp_min(1.0);
    reward_loss = weights.defined() ? (per_row * weights).mean() : per_row.mean();
  }
  auto per_sample = torch::huber_loss(q, y, at::Reduction::None, options_.huber_delta());
  auto loss = weights.defined() ? (per_sample * weights).mean() : per_sample.mean();
  DQNUpdate out;
  if (reward_head) {
    out.reward_loss = reward_loss.item<double>();
    loss = loss + options_.reward_head_weight() * reward_loss;
  }
  out.loss = loss.item<double>();
  if (!std::isfinite(out.loss)) throw_bad_loss(updates_ + 1, out.loss);
  optimizer_->zero_grad();
  loss.backward();
  out.grad_norm = hooked_clipped_norm(online_->parameters(), gradient_hook_, options_.grad_clip_norm());
  if (!std::isfinite(out.grad_norm)) {
    optimizer_->zero_grad();
    throw_bad_gradient(updates_ + 1, out.grad_norm);
  }
  optimizer_->step();
  auto td = (y - q).detach();
  fill_statistics(out, td, q.detach());
  return out;
}

DQNUpdate DQNAgent::update_fused(const Transitions& unsorted, const torch::Tensor& unsorted_weights) {
  torch::NoGradGuard no_grad;
  const int64_t B = unsorted.size(), M = options_.network().num_heads();
  // Rows grouped by head (a stable counting sort), so that every head works on one slice.
  auto head = unsorted.head.contiguous();
  const int64_t* h = head.data_ptr<int64_t>();
  std::vector<int64_t> counts(M, 0);
  bool sorted = true;
  for (int64_t i = 0; i < B; ++i) {
    if (h[i] < 0 || h[i] >= M) throw Error(fmt::format("DQN update: head {} of row {} is not in [0, {})", h[i], i, M));
    ++counts[h[i]];
    if (i > 0 && h[i] < h[i - 1]) sorted = false;
  }
  Transitions batch = unsorted;
  torch::Tensor weights = unsorted_weights, order;
  if (!sorted) {
    order = torch::empty({B}, torch::kLong);
    int64_t* o = order.data_ptr<int64_t>();
    std::vector<int64_t> next(M, 0);
    for (int64_t m = 1; m < M; ++m) next[m] = next[m - 1] + counts[m - 1];
    for (int64_t i = 0; i < B; ++i) o[next[h[i]]++] = i;
    batch = unsorted.index_select(order);
    if (weights.defined()) weights = weights.index_select(0, order);
  }
  online_flat_.ensure();
  target_flat_.ensure();

  // The targets of targets(), from passes over the sorted rows.
  auto y =
      bootstrap_targets(batch, target_->forward_sorted(batch.next_state, counts),
                        options_.double_dqn() ? online_->forward_sorted(batch.next_state, counts) : torch::Tensor());

  torch_modules::MultiHeadDQNTape tape;
  auto q_all = online_->forward_sorted(batch.state, counts, &tape);
  auto action = batch.action.unsqueeze(1);
  auto q = q_all.gather(1, action).squeeze(1);
  auto per_sample = torch::huber_loss(q, y, at::Reduction::None, options_.huber_delta());
  auto loss = weights.defined() ? (per_sample * weights).mean() : per_sample.mean();
  DQNUpdate out;
  out.loss = loss.item<double>();
  if (!std::isfinite(out.loss)) throw_bad_loss(updates_ + 1, out.loss);

  // dL/dQ(s_b, a_b) = w_b · clamp(Q − y, −δ, δ) / B (the Huber derivative), zero elsewhere.
  const double delta = options_.huber_delta();
  auto g = (q - y).clamp_(-delta, delta);
  g = weights.defined() ? (weights / static_cast<double>(B)).mul_(g) : g.div_(static_cast<double>(B));
  auto grad_q = torch::zeros_like(q_all).scatter_(1, action, g.unsqueeze(1));
  online_->backward_sorted(tape, grad_q);

  auto grads = online_flat_.grads();
  if (gradient_hook_) gradient_hook_({grads});
  out.grad_norm = grads.norm().item<double>();
  if (!std::isfinite(out.grad_norm)) {
    grads.zero_();
    throw_bad_gradient(updates_ + 1, out.grad_norm);
  }
  // As torch::nn::utils::clip_grad_norm_: scale by max / (norm + 1e-6) when that is below 1.
  if (options_.grad_clip_norm() > 0) {
    const double coef = options_.grad_clip_norm() / (out.grad_norm + 1e-6);
    if (coef < 1) grads.mul_(coef);
  }
  const auto& adam = static_cast<const torch::optim::AdamOptions&>(optimizer_->param_groups()[0].options());
  int64_t step = 0;
  for (auto* state : adam_states_) {
    state->step(state->step() + 1);
    step = state->step();
  }
  auto values = online_flat_.values();
  torch_modules::adam_step(values, grads, exp_avg_, exp_avg_sq_, step, adam.lr(), std::get<0>(adam.betas()),
                           std::get<1>(adam.betas()), adam.eps());

  auto td = y - q;
  if (order.defined()) td = torch::empty_like(td).index_copy_(0, order, td);  // the batch's order
  fill_statistics(out, td, q);
  return out;
}

void DQNAgent::finish_update() {
  ++updates_;
  torch::NoGradGuard no_grad;
  if (options_.target_update() == TargetUpdate::kPolyak) {
    const double tau = options_.tau();
    if (fused_) {
      online_flat_.ensure();
      target_flat_.ensure();
      target_flat_.values().mul_(1.0 - tau).add_(online_flat_.values(), tau);
    } else {
      auto src = online_->parameters(), dst = target_->parameters();
      for (size_t i = 0; i < src.size(); ++i) dst[i].mul_(1.0 - tau).add_(src[i], tau);
    }
  } else if (updates_ % options_.target_update_every() == 0) {
    sync_target();
  }
}

DQNUpdate DQNAgent::train_step(ReplayBuffer& replay) { return train_step(replay, {}); }

DQNUpdate DQNAgent::train_step(ReplayBuffer& replay, const BatchHook& reshape) {
  auto sample = replay.sample(options_.batch_size(), gen_);
  if (reshape) reshape(sample.batch);
  auto result = update(sample.batch, replay.options().prioritized() ? sample.weights : torch::Tensor());
  replay.update_priorities(sample.indices, result.td_errors);
  return result;
}

void DQNAgent::sync_target() {
  if (!online_flat_.empty()) {  // fused, after the constructor's first copy
    torch::NoGradGuard no_grad;
    online_flat_.ensure();
    target_flat_.ensure();
    target_flat_.values().copy_(online_flat_.values());
  } else {
    torch_modules::copy_parameters(online_, target_);
  }
}

void DQNAgent::save(torch::serialize::OutputArchive& archive) const {
  archive.write("architecture", architecture(options_.network()));
  if (auto kind = network_kind(options_.network()); kind.defined()) archive.write("network_kind", kind);
  torch::serialize::OutputArchive online, target, optimizer;
  online_->save(online);
  target_->save(target);
  torch_modules::save_adam_state(*optimizer_, optimizer);
  archive.write("online", online);
  archive.write("target", target);
  archive.write("optimizer", optimizer);
  archive.write("decisions", torch::tensor(decisions_, torch::kLong));
  archive.write("updates", torch::tensor(updates_, torch::kLong));
  archive.write("generator", gen_.get_state());
}

void DQNAgent::load(torch::serialize::InputArchive& archive) {
  const auto want = architecture(options_.network());
  const auto got = read(archive, "architecture");
  if (!got.sizes().equals(want.sizes()) || !torch::equal(got, want))
    throw Error(fmt::format("agent checkpoint: the network has {}, the configuration wants {}",
                            describe_architecture(got), describe_architecture(want)));
  {  // A checkpoint without the key holds the concat network (written before the equivariant one existed).
    torch::Tensor kind;
    archive.try_read("network_kind", kind);
    const auto want_kind = network_kind(options_.network());
    if (kind.defined() != want_kind.defined() ||
        (kind.defined() && (!kind.sizes().equals(want_kind.sizes()) || !torch::equal(kind, want_kind))))
      throw Error(fmt::format("agent checkpoint: the network is {}, the configuration wants {} (agent.architecture)",
                              describe_kind(kind), describe_kind(want_kind)));
  }
  torch::serialize::InputArchive online, target, optimizer;
  if (!archive.try_read("online", online) || !archive.try_read("target", target) ||
      !archive.try_read("optimizer", optimizer))
    throw Error("agent checkpoint: missing the online / target network or the optimizer state");
  online_->load(online);
  target_->load(target);
  for (auto& p : target_->parameters()) p.set_requires_grad(false);
  if (fused_) optimizer_->state().clear();  // a state missing from the archive starts at 0
  torch_modules::load_adam_state(*optimizer_, optimizer);
  if (fused_) {
    online_flat_.ensure();
    target_flat_.ensure();
    adopt_optimizer_state();
  }
  decisions_ = read(archive, "decisions").item<int64_t>();
  updates_ = read(archive, "updates").item<int64_t>();
  gen_.set_state(read(archive, "generator"));
}

}  // namespace m2as::agents
