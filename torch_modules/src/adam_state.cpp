// Adam's state by parameter position (torch_modules/adam_state.h).
#include "m2as/torch_modules/adam_state.h"

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::torch_modules {
namespace {

constexpr const char* kFormat = "m2as-adam-1";

std::vector<torch::Tensor> all_params(const torch::optim::Adam& optimizer) {
  std::vector<torch::Tensor> params;
  for (const auto& group : optimizer.param_groups())
    for (const auto& p : group.params()) params.push_back(p);
  return params;
}

std::string key_of(const torch::Tensor& p) { return c10::guts::to_string(p.unsafeGetTensorImpl()); }

}  // namespace

void save_adam_state(const torch::optim::Adam& optimizer, torch::serialize::OutputArchive& archive) {
  archive.write("format", c10::IValue(std::string(kFormat)));
  const auto& groups = optimizer.param_groups();
  archive.write("groups", c10::IValue(static_cast<int64_t>(groups.size())));
  for (size_t g = 0; g < groups.size(); ++g) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(groups[g].options());
    archive.write(fmt::format("group_{}/options", g),
                  torch::tensor({o.lr(), std::get<0>(o.betas()), std::get<1>(o.betas()), o.eps(), o.weight_decay(),
                                 o.amsgrad() ? 1.0 : 0.0},
                                torch::kDouble));
    archive.write(fmt::format("group_{}/size", g), c10::IValue(static_cast<int64_t>(groups[g].params().size())));
  }
  const auto params = all_params(optimizer);
  for (size_t i = 0; i < params.size(); ++i) {
    const auto found = optimizer.state().find(key_of(params[i]));
    if (found == optimizer.state().end()) continue;
    const auto& s = static_cast<const torch::optim::AdamParamState&>(*found->second);
    archive.write(fmt::format("param_{}/step", i), c10::IValue(s.step()));
    archive.write(fmt::format("param_{}/exp_avg", i), s.exp_avg());
    archive.write(fmt::format("param_{}/exp_avg_sq", i), s.exp_avg_sq());
    if (s.max_exp_avg_sq().defined()) archive.write(fmt::format("param_{}/max_exp_avg_sq", i), s.max_exp_avg_sq());
  }
}

void load_adam_state(torch::optim::Adam& optimizer, torch::serialize::InputArchive& archive) {
  c10::IValue format;
  if (!archive.try_read("format", format) || !format.isString() || format.toStringRef() != kFormat) {
    optimizer.load(archive);  // LibTorch's own format
    return;
  }
  c10::IValue groups;
  archive.read("groups", groups);
  auto& mine = optimizer.param_groups();
  if (!groups.isInt() || groups.toInt() != static_cast<int64_t>(mine.size()))
    throw Error(fmt::format("optimizer state: {} parameter groups stored, {} expected",
                            groups.isInt() ? groups.toInt() : -1, mine.size()));
  for (size_t g = 0; g < mine.size(); ++g) {
    c10::IValue size;
    torch::Tensor o;
    archive.read(fmt::format("group_{}/size", g), size);
    archive.read(fmt::format("group_{}/options", g), o);
    if (!size.isInt() || size.toInt() != static_cast<int64_t>(mine[g].params().size()) || o.numel() != 6 ||
        o.scalar_type() != torch::kDouble)
      throw Error(fmt::format("optimizer state: group {} does not fit the model's parameters", g));
    auto& options = static_cast<torch::optim::AdamOptions&>(mine[g].options());
    const auto v = o.contiguous();
    const double* d = v.data_ptr<double>();
    options.lr(d[0]).betas({d[1], d[2]}).eps(d[3]).weight_decay(d[4]).amsgrad(d[5] != 0.0);
  }
  const auto params = all_params(optimizer);
  optimizer.state().clear();
  for (size_t i = 0; i < params.size(); ++i) {
    c10::IValue step;
    if (!archive.try_read(fmt::format("param_{}/step", i), step)) continue;
    torch::Tensor m, v, vmax;
    archive.read(fmt::format("param_{}/exp_avg", i), m);
    archive.read(fmt::format("param_{}/exp_avg_sq", i), v);
    archive.try_read(fmt::format("param_{}/max_exp_avg_sq", i), vmax);
    if (!step.isInt() || !m.sizes().equals(params[i].sizes()) || !v.sizes().equals(params[i].sizes()) ||
        (vmax.defined() && !vmax.sizes().equals(params[i].sizes())))
      throw Error(fmt::format("optimizer state: parameter {} does not fit (sizes {} in the model)", i,
                              fmt::join(params[i].sizes(), " x ")));
    auto state = std::make_unique<torch::optim::AdamParamState>();
    state->step(step.toInt());
    state->exp_avg(m.clone());
    state->exp_avg_sq(v.clone());
    if (vmax.defined()) state->max_exp_avg_sq(vmax.clone());
    optimizer.state()[key_of(params[i])] = std::move(state);
  }
}

}  // namespace m2as::torch_modules
