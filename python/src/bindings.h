// What the Python module's translation units share (docs/python.md): the config readers, the tensor argument check
// and the adapter that makes a Python callable an agents::Policy.
#pragma once

#include <torch/extension.h>

#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"

namespace m2as::python {

namespace py = pybind11;

/// The perceived environment as a Gymnasium-style vector environment (bind_env.cpp).
void bind_env(py::module_& m);
/// The world, maps, the M²VAE, the baselines and the evaluation (bind_models.cpp).
void bind_models(py::module_& m);

/// A config from Python: a path (str or os.PathLike) to a YAML file, or a dict (read as its JSON text, which is YAML),
/// with `sets` (`key=value`, as --set) applied in order.
trainers::Config config_of(const py::object& config, const std::vector<std::string>& sets);
/// An RL config (`m2as train`'s) from Python, read and checked as the command reads it.
trainers::RLConfig rl_config_of(const py::object& config, const std::vector<std::string>& sets);
/// `value` as a tensor (a torch.Tensor as it is, anything else through torch.as_tensor).
torch::Tensor as_tensor(const py::handle& value);

/// A Python callable as a policy: `fn({"state", "head", "mask"})` of B deciding rows returns B actions (a tensor, array
/// or list of ints), each valid under its row's mask (m2as::Error naming the policy and the row otherwise). act()
/// holds the GIL only while it calls `fn`.
class CallablePolicy : public agents::Policy {
 public:
  CallablePolicy(py::object fn, std::string name) : fn_(std::move(fn)), name_(std::move(name)) {}
  ~CallablePolicy() override;
  torch::Tensor act(const agents::Decision& decision) override;
  std::string name() const override { return name_; }

 private:
  py::object fn_;
  std::string name_;
};

/// m2as::Error unless every row of `actions` (int64 [B]) is a valid action of its row of `mask` (bool [B, A]), the
/// rows whose `active` (bool [B]; undefined: every row) is false aside; `who` and `row_name(b)` name them.
void check_actions_valid(const torch::Tensor& actions, const torch::Tensor& mask, const torch::Tensor& active,
                         const std::string& who, const std::function<std::string(int64_t)>& row_name);

}  // namespace m2as::python
