// Curiosity as a reward (docs/design.md#curiosity): the ICM's training on replay windows and its normalised return.
#include "m2as/agents/curiosity.h"

#include <fmt/format.h>

#include <cmath>

#include "gradients.h"
#include "m2as/core/error.h"
#include "m2as/torch_modules/adam_state.h"

namespace m2as::agents {
namespace {

torch::Tensor read(torch::serialize::InputArchive& archive, const std::string& key) {
  torch::Tensor t;
  if (!archive.try_read(key, t)) throw Error("curiosity checkpoint: missing '" + key + "'");
  return t;
}

// The module's sizes as a tensor, compared by load(): X, A, M, F, |encoder|, encoder…, |inverse|, inverse…, forward….
torch::Tensor sizes(const torch_modules::ICMOptions& o) {
  std::vector<int64_t> v{o.input_dim(), o.num_actions(), o.num_heads(), o.feature_dim()};
  for (const auto* hidden : {&o.encoder_hidden(), &o.inverse_hidden(), &o.forward_hidden()}) {
    v.push_back(static_cast<int64_t>(hidden->size()));
    v.insert(v.end(), hidden->begin(), hidden->end());
  }
  return torch::tensor(v, torch::kLong);
}

}  // namespace

void RunningMoments::add(const torch::Tensor& values) {
  const auto v = values.detach().to(torch::kDouble).flatten();
  const int64_t n = v.numel();
  if (n == 0) return;
  const double mean = v.mean().item<double>(), m2 = (v - mean).pow(2).sum().item<double>();
  const double total = static_cast<double>(count_ + n), delta = mean - mean_;
  m2_ += m2 + delta * delta * static_cast<double>(count_) * static_cast<double>(n) / total;
  mean_ += delta * static_cast<double>(n) / total;
  count_ += n;
}

torch::Tensor RunningMoments::state() const {
  return torch::tensor({static_cast<double>(count_), mean_, m2_}, torch::kDouble);
}

void RunningMoments::set_state(const torch::Tensor& state) {
  if (state.numel() != 3) throw Error("curiosity checkpoint: the reward moments must be [count, mean, M2]");
  const auto s = state.to(torch::kDouble).contiguous();
  const double* p = s.data_ptr<double>();
  if (!(p[0] >= 0) || !std::isfinite(p[1]) || !(p[2] >= 0))
    throw Error("curiosity checkpoint: the reward moments are not a count, a mean and a sum of squares");
  count_ = static_cast<int64_t>(p[0]);
  mean_ = p[1];
  m2_ = p[2];
}

Curiosity::Curiosity(CuriosityOptions options)
    : options_(std::move(options)),
      icm_(options_.icm()),
      gen_(at::make_generator<at::CPUGeneratorImpl>(options_.seed())) {
  const auto& o = options_;
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error("curiosity: " + what);
  };
  require(o.lr() > 0, fmt::format("lr must be positive, got {}", o.lr()));
  require(o.batch_size() > 0, fmt::format("batch_size must be positive, got {}", o.batch_size()));
  require(o.updates_per_update() >= 0, fmt::format("updates_per_update must be >= 0, got {}", o.updates_per_update()));
  icm_->reset_parameters(gen_);
  optimizer_ = std::make_unique<torch::optim::Adam>(icm_->parameters(), torch::optim::AdamOptions(o.lr()));
}

Curiosity::Steps Curiosity::valid_steps(const Transitions& b) const {
  const auto& o = options_.icm();
  if (!b.curiosity_obs.defined() || !b.curiosity_action.defined() || !b.curiosity_mask.defined() ||
      b.curiosity_obs.dim() != 3 || b.curiosity_obs.size(2) != o.input_dim() || b.curiosity_action.dim() != 2 ||
      b.curiosity_obs.size(1) != b.curiosity_action.size(1) + 1 ||
      b.curiosity_mask.sizes() != c10::IntArrayRef({b.size(), b.curiosity_action.size(1), o.num_actions()}))
    throw Error(fmt::format(
        "curiosity: the batch has no windows of observations of size {} and {} actions (replay.curiosity_dim)",
        o.input_dim(), o.num_actions()));
  const int64_t B = b.size(), n = b.curiosity_action.size(1), X = o.input_dim();
  Steps s;
  s.index = (b.curiosity_action.flatten() >= 0).nonzero().flatten();
  const auto rows = torch::div(s.index, n, "floor"), j = s.index.remainder(n);
  const auto obs = b.curiosity_obs.reshape({B * (n + 1), X});
  s.obs = obs.index_select(0, rows * (n + 1) + j);
  s.next_obs = obs.index_select(0, rows * (n + 1) + j + 1);
  s.head = b.head.index_select(0, rows);
  s.action = b.curiosity_action.flatten().index_select(0, s.index);
  s.mask = b.curiosity_mask.reshape({B * n, o.num_actions()}).index_select(0, s.index);
  return s;
}

torch::Tensor Curiosity::valid_rewards(const Steps& s) {
  return s.index.numel() > 0 ? icm_->intrinsic_reward(s.obs, s.head, s.action, s.next_obs) : torch::zeros({0});
}

torch::Tensor Curiosity::on_windows(const Transitions& batch, const Steps& s, const torch::Tensor& values) {
  const int64_t B = batch.size(), n = batch.curiosity_action.size(1);
  return torch::zeros({B * n}).index_put_({s.index}, values).view({B, n});
}

torch::Tensor Curiosity::step_rewards(const Transitions& batch) {
  const auto s = valid_steps(batch);
  return on_windows(batch, s, valid_rewards(s));
}

double Curiosity::reward_scale() const {
  if (!options_.normalize() || moments_.count() < 2) return 1.0;
  return options_.icm().eta() / std::sqrt(moments_.variance() + 1e-12);
}

torch::Tensor Curiosity::intrinsic_returns(const Transitions& batch, double gamma) {
  const auto s = valid_steps(batch);
  const auto valid = valid_rewards(s);
  if (options_.normalize()) moments_.add(valid);
  const auto r = on_windows(batch, s, valid);
  const int64_t n = r.size(1);
  auto discount = torch::pow(gamma, torch::arange(n, torch::kDouble)).to(torch::kFloat);
  return (r * discount).sum(1) * static_cast<float>(reward_scale());
}

CuriosityUpdate Curiosity::update(const Transitions& batch) {
  const auto s = valid_steps(batch);
  CuriosityUpdate out;
  if (s.index.numel() == 0) return out;
  auto losses = icm_->losses(s.obs, s.head, s.action, s.next_obs, s.mask);
  out.loss = losses.total.item<double>();
  if (!std::isfinite(out.loss))
    throw Error(fmt::format("curiosity update {}: the ICM's loss is {}; no step was taken", updates_ + 1, out.loss));
  out.inverse_loss = losses.inverse.mean().item<double>();
  out.forward_loss = losses.forward.mean().item<double>();
  optimizer_->zero_grad();
  losses.total.backward();
  out.grad_norm = hooked_clipped_norm(icm_->parameters(), gradient_hook_, options_.grad_clip_norm());
  if (!std::isfinite(out.grad_norm)) {
    optimizer_->zero_grad();
    throw Error(fmt::format("curiosity update {}: the ICM's gradient norm is {}; no step was taken", updates_ + 1,
                            out.grad_norm));
  }
  optimizer_->step();
  ++updates_;
  return out;
}

CuriosityUpdate Curiosity::train_step(const ReplayBuffer& replay) {
  CuriosityUpdate mean;
  const int64_t U = options_.updates_per_update();
  if (replay.size() == 0 || U == 0) return mean;
  for (int64_t u = 0; u < U; ++u) {
    const auto u_out = update(replay.get(at::randint(replay.size(), {options_.batch_size()}, gen_, torch::kLong)));
    mean.loss += u_out.loss / U;
    mean.inverse_loss += u_out.inverse_loss / U;
    mean.forward_loss += u_out.forward_loss / U;
    mean.grad_norm += u_out.grad_norm / U;
  }
  return mean;
}

void Curiosity::save(torch::serialize::OutputArchive& archive) const {
  archive.write("sizes", sizes(options_.icm()));
  torch::serialize::OutputArchive module, optimizer;
  icm_->save(module);
  torch_modules::save_adam_state(*optimizer_, optimizer);
  archive.write("icm", module);
  archive.write("optimizer", optimizer);
  archive.write("moments", moments_.state());
  archive.write("updates", torch::tensor(updates_, torch::kLong));
  archive.write("generator", gen_.get_state());
}

void Curiosity::load(torch::serialize::InputArchive& archive) {
  const auto want = sizes(options_.icm()), got = read(archive, "sizes").to(torch::kLong).contiguous();
  if (!got.sizes().equals(want.sizes()) || !torch::equal(got, want))
    throw Error(fmt::format(
        "curiosity checkpoint: the ICM has sizes [{}], the configuration wants [{}] (curiosity.*)",
        fmt::join(std::vector<int64_t>(got.data_ptr<int64_t>(), got.data_ptr<int64_t>() + got.numel()), ", "),
        fmt::join(std::vector<int64_t>(want.data_ptr<int64_t>(), want.data_ptr<int64_t>() + want.numel()), ", ")));
  torch::serialize::InputArchive module, optimizer;
  if (!archive.try_read("icm", module) || !archive.try_read("optimizer", optimizer))
    throw Error("curiosity checkpoint: missing the ICM or its optimizer state");
  icm_->load(module);
  torch_modules::load_adam_state(*optimizer_, optimizer);
  moments_.set_state(read(archive, "moments"));
  updates_ = read(archive, "updates").item<int64_t>();
  gen_.set_state(read(archive, "generator"));
}

}  // namespace m2as::agents
