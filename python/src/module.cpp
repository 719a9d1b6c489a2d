// The Python module `m2as._m2as` (docs/python.md): m2as::Error as the Python exception m2as.Error with the same
// one-line message, the shared readers, and the bindings of bind_env.cpp and bind_models.cpp.
#include <fmt/format.h>

#include "bindings.h"
#include "m2as/core/error.h"
#include "m2as/core/memory.h"
#include "m2as/core/version.h"

namespace m2as::python {

trainers::Config config_of(const py::object& config, const std::vector<std::string>& sets) {
  if (py::isinstance<py::dict>(config)) {
    const auto text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    auto c = trainers::Config::parse(text, "config dict");
    for (const auto& s : sets) c.apply_override(s);
    return c;
  }
  if (py::isinstance<py::str>(config) || py::hasattr(config, "__fspath__")) {
    const auto path = py::module_::import("os").attr("fspath")(config).cast<std::string>();
    return trainers::Config::load(path, sets);
  }
  throw Error(fmt::format("config: give a YAML file's path or a dict, not a {}",
                          py::str(py::type::of(config).attr("__name__")).cast<std::string>()));
}

trainers::RLConfig rl_config_of(const py::object& config, const std::vector<std::string>& sets) {
  auto c = config_of(config, sets);
  return trainers::read_rl_config(c);
}

torch::Tensor as_tensor(const py::handle& value) {
  if (THPVariable_Check(value.ptr())) return py::cast<torch::Tensor>(value);
  return py::cast<torch::Tensor>(py::module_::import("torch").attr("as_tensor")(value));
}

void check_actions_valid(const torch::Tensor& actions, const torch::Tensor& mask, const torch::Tensor& active,
                         const std::string& who, const std::function<std::string(int64_t)>& row_name) {
  const int64_t A = mask.size(1);
  const auto a = actions.contiguous();
  const auto m = mask.contiguous();
  const auto act = active.defined() ? active.contiguous() : active;
  const int64_t* pa = a.data_ptr<int64_t>();
  const bool* pm = m.data_ptr<bool>();
  const bool* pact = act.defined() ? act.data_ptr<bool>() : nullptr;
  for (int64_t b = 0; b < a.numel(); ++b) {
    if (pact && !pact[b]) continue;
    if (pa[b] >= 0 && pa[b] < A && pm[b * A + pa[b]]) continue;
    std::vector<int64_t> valid;
    for (int64_t j = 0; j < A; ++j)
      if (pm[b * A + j]) valid.push_back(j);
    throw Error(fmt::format("{}: action {} of {} is not valid (valid: {}; {} is NOP)", who, pa[b], row_name(b),
                            fmt::join(valid, ", "), A - 1));
  }
}

CallablePolicy::~CallablePolicy() {
  py::gil_scoped_acquire gil;  // the callable's reference is dropped under the GIL
  fn_ = py::object();
}

torch::Tensor CallablePolicy::act(const agents::Decision& d) {
  torch::Tensor actions;
  {
    py::gil_scoped_acquire gil;
    py::dict input;
    input["state"] = d.input.state;
    input["head"] = d.input.head;
    input["mask"] = d.input.mask;
    py::object out;
    try {
      out = fn_(input);
    } catch (py::error_already_set& e) {
      throw Error(fmt::format("policy '{}' raised {}", name_, e.what()));
    }
    actions = as_tensor(out);
  }
  const int64_t B = d.input.mask.size(0);
  if (actions.numel() != B || actions.dim() > 1 || actions.is_floating_point() || actions.is_complex())
    throw Error(fmt::format(
        "policy '{}': returned {} {} for {} decisions (give {} integer actions)", name_,
        actions.dim() == 0 ? std::string("a scalar") : fmt::format("[{}]", fmt::join(actions.sizes(), ", ")),
        std::string(actions.dtype().name()), B, B));
  actions = actions.reshape({B}).to(torch::kLong);
  check_actions_valid(actions, d.input.mask, torch::Tensor(), fmt::format("policy '{}'", name_),
                      [](int64_t b) { return fmt::format("decision row {}", b); });
  return actions;
}

}  // namespace m2as::python

PYBIND11_MODULE(_m2as, m) {
  namespace py = pybind11;
  m.doc() = "m2as: multi-modal active sensing with a perceived environment (docs/python.md)";
  m.attr("__version__") = m2as::version();
  py::register_exception<m2as::Error>(m, "Error", PyExc_RuntimeError);
  m.def(
      "keep_freed_memory", [] { return m2as::keep_freed_memory(); },
      "Keep freed memory in the process, as the m2as command and the benchmarks do (glibc's malloc settings, "
      "docs/benchmarks.md#threads): faster steps, the same numbers. Changes the whole process, so it is the "
      "program's choice; returns False where the C library has no such setting.");
  m2as::python::bind_env(m);
  m2as::python::bind_models(m);
}
