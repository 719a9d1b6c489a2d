// Replay of docs/design.md#replay: preallocated structure of arrays, ring index, uniform or prioritised
// sampling (Schaul et al. 2016: stratified over the sum tree, weights (N·P(i))^−β / max w).
#include "m2as/agents/replay.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "m2as/core/error.h"

namespace m2as::agents {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw Error("replay: " + what);
}

std::string shape(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  return fmt::format("{} [{}]", c10::toString(t.scalar_type()), fmt::join(t.sizes(), ", "));
}

// `t` as dtype [n, width...] or m2as::Error naming the field.
torch::Tensor field(const torch::Tensor& t, const char* name, std::vector<int64_t> sizes, torch::ScalarType dtype,
                    bool floating) {
  bool ok = t.defined() && t.sizes() == c10::IntArrayRef(sizes);
  if (ok) ok = floating ? (t.is_floating_point() || t.scalar_type() == torch::kBool) : t.scalar_type() == dtype;
  require(ok, fmt::format("field '{}': expected {} [{}], got {}", name, c10::toString(dtype), fmt::join(sizes, ", "),
                          shape(t)));
  return t.to(dtype);
}

int64_t physical_memory() { return static_cast<int64_t>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGE_SIZE); }

torch::Tensor read(torch::serialize::InputArchive& archive, const std::string& key) {
  torch::Tensor t;
  if (!archive.try_read(key, t)) throw Error("replay checkpoint: missing '" + key + "'");
  return t;
}

}  // namespace

int64_t ReplayBuffer::bytes_needed(const ReplayOptions& o) {
  const int64_t row =
      2 * o.state_dim() * 4 + 8 + 8 + 4 + o.num_actions() + 4 + 4 + (o.candidate_rewards() ? o.num_actions() * 5 : 0) +
      (o.curiosity_dim() > 0 ? (o.n_step() + 1) * o.curiosity_dim() * 4 + o.n_step() * (8 + o.num_actions()) : 0);
  int64_t tree = 0;
  if (o.prioritized()) {
    int64_t leaves = 1;
    while (leaves < o.capacity()) leaves *= 2;
    tree = 2 * (2 * leaves) * 8;  // sum and min trees of doubles
  }
  return o.capacity() * row + tree;
}

ReplayBuffer::ReplayBuffer(ReplayOptions options) : options_(std::move(options)) {
  const auto& o = options_;
  require(o.capacity() > 0, fmt::format("capacity must be positive, got {}", o.capacity()));
  require(o.state_dim() > 0, fmt::format("state_dim must be positive, got {}", o.state_dim()));
  require(o.num_actions() > 0, fmt::format("num_actions must be positive, got {}", o.num_actions()));
  require(o.alpha() >= 0, fmt::format("alpha must be >= 0, got {}", o.alpha()));
  require(o.beta_start() >= 0 && o.beta_end() >= 0,
          fmt::format("beta_start and beta_end must be >= 0, got {} and {}", o.beta_start(), o.beta_end()));
  require(!o.prioritized() || o.eps() > 0, fmt::format("eps must be > 0, got {}", o.eps()));
  require(o.n_step() >= 1, fmt::format("n_step must be >= 1, got {}", o.n_step()));
  require(o.gamma() >= 0 && o.gamma() <= 1, fmt::format("gamma must be in [0, 1], got {}", o.gamma()));
  require(o.max_memory_fraction() > 0,
          fmt::format("max_memory_fraction must be positive, got {}", o.max_memory_fraction()));
  const double need = static_cast<double>(bytes_needed(o)), ram = static_cast<double>(physical_memory());
  if (need > o.max_memory_fraction() * ram)
    throw Error(
        fmt::format("replay: capacity {} (state {}, actions {}) needs {:.1f} MiB, more than {:.0f}% of the physical "
                    "memory ({:.1f} MiB); lower the replay capacity",
                    o.capacity(), o.state_dim(), o.num_actions(), need / (1 << 20), 100 * o.max_memory_fraction(),
                    ram / (1 << 20)));
  const int64_t C = o.capacity(), S = o.state_dim(), A = o.num_actions();
  data_ = {torch::zeros({C, S}),
           torch::zeros({C}, torch::kLong),
           torch::zeros({C}, torch::kLong),
           torch::zeros({C}),
           torch::zeros({C, S}),
           torch::zeros({C, A}, torch::kBool),
           torch::zeros({C}),
           torch::zeros({C})};
  if (o.candidate_rewards()) {
    data_.candidate_reward = torch::zeros({C, A});
    data_.candidate_valid = torch::zeros({C, A}, torch::kBool);
  }
  require(o.curiosity_dim() >= 0, fmt::format("curiosity_dim must be >= 0, got {}", o.curiosity_dim()));
  if (o.curiosity_dim() > 0) {
    const int64_t n = o.n_step();
    data_.curiosity_obs = torch::zeros({C, n + 1, o.curiosity_dim()});
    data_.curiosity_action = torch::full({C, n}, -1, torch::kLong);
    data_.curiosity_mask = torch::zeros({C, n, A}, torch::kBool);
  }
  if (o.prioritized()) tree_ = std::make_unique<SumTree>(C);
}

void ReplayBuffer::add(const Transitions& t) {
  const int64_t n = t.size();
  if (n == 0) return;
  const int64_t C = options_.capacity(), S = options_.state_dim(), A = options_.num_actions();
  Transitions rows{field(t.state, "state", {n, S}, torch::kFloat, true),
                   field(t.head, "head", {n}, torch::kLong, false),
                   field(t.action, "action", {n}, torch::kLong, false),
                   field(t.reward, "reward", {n}, torch::kFloat, true),
                   field(t.next_state, "next_state", {n, S}, torch::kFloat, true),
                   field(t.next_mask, "next_mask", {n, A}, torch::kBool, false),
                   field(t.done, "done", {n}, torch::kFloat, true),
                   t.discount.defined() ? field(t.discount, "discount", {n}, torch::kFloat, true)
                                        : torch::full({n}, options_.gamma())};
  if (options_.candidate_rewards()) {
    rows.candidate_reward = field(t.candidate_reward, "candidate_reward", {n, A}, torch::kFloat, true);
    rows.candidate_valid = field(t.candidate_valid, "candidate_valid", {n, A}, torch::kBool, false);
  }
  const int64_t X = options_.curiosity_dim(), window = options_.n_step();
  if (X > 0) {
    rows.curiosity_obs = field(t.curiosity_obs, "curiosity_obs", {n, window + 1, X}, torch::kFloat, true);
    rows.curiosity_action = field(t.curiosity_action, "curiosity_action", {n, window}, torch::kLong, false);
    rows.curiosity_mask = field(t.curiosity_mask, "curiosity_mask", {n, window, A}, torch::kBool, false);
  }
  // Rows beyond the capacity would be overwritten within this call: keep the last C.
  const int64_t skip = std::max<int64_t>(0, n - C), k = n - skip;
  if (skip > 0) rows = rows.index_select(torch::arange(skip, n));
  auto slots = (torch::arange(k) + (next_ + skip)).remainder(C);
  auto put = [&](torch::Tensor& dst, const torch::Tensor& src) { dst.index_copy_(0, slots, src); };
  put(data_.state, rows.state);
  put(data_.head, rows.head);
  put(data_.action, rows.action);
  put(data_.reward, rows.reward);
  put(data_.next_state, rows.next_state);
  put(data_.next_mask, rows.next_mask);
  put(data_.done, rows.done);
  put(data_.discount, rows.discount);
  if (options_.candidate_rewards()) {
    put(data_.candidate_reward, rows.candidate_reward);
    put(data_.candidate_valid, rows.candidate_valid);
  }
  if (X > 0) {
    put(data_.curiosity_obs, rows.curiosity_obs);
    put(data_.curiosity_action, rows.curiosity_action);
    put(data_.curiosity_mask, rows.curiosity_mask);
  }
  if (tree_)
    for (int64_t j = 0; j < k; ++j) tree_->set((next_ + skip + j) % C, max_priority_);
  next_ = (next_ + n) % C;
  size_ = std::min(C, size_ + n);
}

double ReplayBuffer::beta() const {
  const auto& o = options_;
  if (o.beta_steps() <= 0) return o.beta_end();
  const double frac = std::min(1.0, static_cast<double>(sample_calls_) / o.beta_steps());
  return o.beta_start() + frac * (o.beta_end() - o.beta_start());
}

ReplaySample ReplayBuffer::sample(int64_t batch_size, at::Generator gen) {
  require(size_ > 0, "cannot sample from an empty replay buffer");
  require(batch_size > 0, fmt::format("batch size must be positive, got {}", batch_size));
  ReplaySample out;
  if (!tree_) {
    out.indices = at::randint(size_, {batch_size}, gen, torch::kLong);
    out.weights = torch::ones({batch_size});
  } else {
    // Stratified: one draw from each of B equal segments of the priority mass.
    const double total = tree_->total(), segment = total / batch_size, beta = this->beta();
    auto u = at::rand({batch_size}, gen, torch::kDouble);
    const auto ua = u.accessor<double, 1>();
    out.indices = torch::empty({batch_size}, torch::kLong);
    auto w = torch::empty({batch_size}, torch::kDouble);
    auto ia = out.indices.accessor<int64_t, 1>();
    auto wa = w.accessor<double, 1>();
    // w_i / max_j w_j = (N·p_i/Σ)^−β / (N·p_min/Σ)^−β = (p_i / p_min)^−β.
    const double p_min = tree_->min();
    for (int64_t j = 0; j < batch_size; ++j) {
      ia[j] = tree_->find((j + ua[j]) * segment);
      wa[j] = std::pow(tree_->get(ia[j]) / p_min, -beta);
    }
    out.weights = w.to(torch::kFloat);
  }
  ++sample_calls_;
  out.batch = data_.index_select(out.indices);
  return out;
}

void ReplayBuffer::update_priorities(const torch::Tensor& indices, const torch::Tensor& td_errors) {
  if (!tree_) return;
  require(indices.dim() == 1 && td_errors.dim() == 1 && indices.size(0) == td_errors.size(0),
          fmt::format("update_priorities: expected indices [B] and td_errors [B], got {} and {}", shape(indices),
                      shape(td_errors)));
  auto idx = indices.to(torch::kLong).contiguous();
  auto td = td_errors.detach().to(torch::kDouble).contiguous();
  const auto ia = idx.accessor<int64_t, 1>();
  const auto da = td.accessor<double, 1>();
  for (int64_t j = 0; j < idx.size(0); ++j) {
    require(ia[j] >= 0 && ia[j] < size_, fmt::format("update_priorities: slot {} is not stored", ia[j]));
    const double p = std::pow(std::abs(da[j]) + options_.eps(), options_.alpha());
    require(std::isfinite(p), fmt::format("update_priorities: TD error of slot {} is {}", ia[j], da[j]));
    tree_->set(ia[j], p);
    max_priority_ = std::max(max_priority_, p);
  }
}

Transitions ReplayBuffer::get(const torch::Tensor& indices) const { return data_.index_select(indices); }

double ReplayBuffer::priority(int64_t i) const {
  require(tree_ != nullptr, "priority(): the replay is not prioritised");
  return tree_->get(i);
}

void ReplayBuffer::save(torch::serialize::OutputArchive& archive) const {
  auto scalar = [](int64_t v) { return torch::tensor(v, torch::kLong); };
  archive.write("capacity", scalar(options_.capacity()));
  archive.write("state_dim", scalar(options_.state_dim()));
  archive.write("num_actions", scalar(options_.num_actions()));
  archive.write("size", scalar(size_));
  archive.write("next", scalar(next_));
  archive.write("sample_calls", scalar(sample_calls_));
  archive.write("max_priority", torch::tensor(max_priority_, torch::kDouble));
  auto stored = [&](const torch::Tensor& t) { return t.narrow(0, 0, size_).clone(); };
  archive.write("state", stored(data_.state));
  archive.write("head", stored(data_.head));
  archive.write("action", stored(data_.action));
  archive.write("reward", stored(data_.reward));
  archive.write("next_state", stored(data_.next_state));
  archive.write("next_mask", stored(data_.next_mask));
  archive.write("done", stored(data_.done));
  archive.write("discount", stored(data_.discount));
  if (options_.candidate_rewards()) {
    archive.write("candidate_reward", stored(data_.candidate_reward));
    archive.write("candidate_valid", stored(data_.candidate_valid));
  }
  if (options_.curiosity_dim() > 0) {
    archive.write("curiosity_obs", stored(data_.curiosity_obs));
    archive.write("curiosity_action", stored(data_.curiosity_action));
    archive.write("curiosity_mask", stored(data_.curiosity_mask));
  }
  if (tree_) archive.write("priorities", torch::tensor(tree_->leaves(), torch::kDouble));
}

void ReplayBuffer::load(torch::serialize::InputArchive& archive) {
  auto scalar = [&](const char* key) { return read(archive, key).item<int64_t>(); };
  auto match = [&](const char* key, int64_t want) {
    const int64_t got = scalar(key);
    if (got != want) throw Error(fmt::format("replay checkpoint: {} is {}, the replay options say {}", key, got, want));
  };
  match("capacity", options_.capacity());
  match("state_dim", options_.state_dim());
  match("num_actions", options_.num_actions());
  const int64_t size = scalar("size"), next = scalar("next");
  require(
      size >= 0 && size <= options_.capacity() && next >= 0 && next < options_.capacity(),
      fmt::format("replay checkpoint: size {} / next slot {} do not fit capacity {}", size, next, options_.capacity()));
  torch::NoGradGuard no_grad;
  auto fill = [&](torch::Tensor& dst, const char* key) {
    auto src = read(archive, key);
    std::vector<int64_t> want(dst.sizes().begin(), dst.sizes().end());
    want[0] = size;
    if (src.sizes() != c10::IntArrayRef(want) || src.scalar_type() != dst.scalar_type())
      throw Error(fmt::format("replay checkpoint: '{}' is {}, expected {} [{}]", key, shape(src),
                              c10::toString(dst.scalar_type()), fmt::join(want, ", ")));
    dst.zero_();
    dst.narrow(0, 0, size).copy_(src);
  };
  fill(data_.state, "state");
  fill(data_.head, "head");
  fill(data_.action, "action");
  fill(data_.reward, "reward");
  fill(data_.next_state, "next_state");
  fill(data_.next_mask, "next_mask");
  fill(data_.done, "done");
  fill(data_.discount, "discount");
  if (options_.candidate_rewards()) {
    fill(data_.candidate_reward, "candidate_reward");
    fill(data_.candidate_valid, "candidate_valid");
  }
  if (options_.curiosity_dim() > 0) {
    fill(data_.curiosity_obs, "curiosity_obs");
    fill(data_.curiosity_action, "curiosity_action");
    fill(data_.curiosity_mask, "curiosity_mask");
    data_.curiosity_action.narrow(0, size, options_.capacity() - size).fill_(-1);
  }
  size_ = size;
  next_ = next;
  sample_calls_ = scalar("sample_calls");
  max_priority_ = read(archive, "max_priority").item<double>();
  if (tree_) {
    tree_ = std::make_unique<SumTree>(options_.capacity());
    torch::Tensor p;
    if (archive.try_read("priorities", p)) {
      require(p.numel() == options_.capacity(), "replay checkpoint: 'priorities' has the wrong size");
      const auto pa = p.to(torch::kDouble).contiguous();
      const double* v = pa.data_ptr<double>();
      for (int64_t i = 0; i < size_; ++i) tree_->set(i, v[i]);
    } else {  // saved from a uniform replay: every stored row starts with the max priority
      for (int64_t i = 0; i < size_; ++i) tree_->set(i, max_priority_);
    }
  }
}

}  // namespace m2as::agents
