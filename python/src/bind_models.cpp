// m2as.World, m2as.GridMap, m2as.M2VAE, m2as.policy and m2as.evaluate (docs/python.md): the world made from a config
// and seed and drawn, ROS maps, the frozen M²VAE's encode / fuse / decode, the baselines by name on an environment,
// and `m2as evaluate`'s files for a Python policy beside the trained one and the baselines.
#include <fmt/format.h>

#include <opencv2/core.hpp>

#include "bindings.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"
#include "m2as/envs/world/modality.h"
#include "m2as/envs/world/render.h"
#include "m2as/envs/world/ros_map.h"
#include "m2as/torch_modules/subsets.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/evaluate_run.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "m2as/trainers/world/world_config.h"
#include "vector_env.h"

namespace m2as::python {

namespace {

struct PyGridMap {
  envs::GridMap map;
};

// A baseline (or the trained network) by name, deciding for one environment's robots.
struct PyPolicy {
  std::shared_ptr<VectorEnv> env;
  std::unique_ptr<agents::Policy> policy;
};

py::tuple pair(double x, double y) { return py::make_tuple(x, y); }

// The index of modality `m` (a name or an index) of `vae`.
int64_t modality_index(const torch_modules::M2VAE& vae, const py::object& m) {
  const auto& names = vae->modality_names();
  if (py::isinstance<py::str>(m)) {
    const auto name = m.cast<std::string>();
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int64_t>(i);
    throw Error(fmt::format("M2VAE: no modality '{}' (it has {})", name, fmt::join(names, ", ")));
  }
  const auto i = m.cast<int64_t>();
  if (i < 0 || i >= static_cast<int64_t>(names.size()))
    throw Error(fmt::format("M2VAE: modality {} is not in [0, {})", i, names.size()));
  return i;
}

// A float [B, D_m] input of modality `m`, checked against its size.
torch::Tensor modality_input(const torch_modules::M2VAE& vae, int64_t m, const py::handle& value) {
  auto x = as_tensor(value).to(torch::kFloat);
  const auto& spec = vae->options().modalities().at(static_cast<size_t>(m));
  if (x.dim() == 1) x = x.unsqueeze(0);
  if (x.dim() != 2 || x.size(1) != spec.size)
    throw Error(fmt::format("M2VAE: {} readings must be [B, {}], not {}", spec.name, spec.size,
                            fmt::format("[{}]", fmt::join(x.sizes(), ", "))));
  return x.contiguous();
}

py::dict object_dict(const envs::World& w, const envs::Object& o) {
  py::dict d;
  d["position"] = pair(o.position.x(), o.position.y());
  d["size"] = o.size;
  d["orientation"] = o.orientation;
  d["class_id"] = o.class_id;
  d["class_name"] = w.classes.at(o.class_id).name;
  return d;
}

torch::Tensor rgb_image(const cv::Mat& bgr) {
  auto t = torch::from_blob(bgr.data, {bgr.rows, bgr.cols, 3}, torch::kUInt8);
  return t.flip({2}).contiguous();  // a copy, in RGB
}

void bind_world(py::module_& m) {
  py::class_<PyGridMap>(m, "GridMap", "An occupancy grid: cells free (0), occupied (1) or unknown (2).")
      .def_property_readonly("width", [](const PyGridMap& g) { return g.map.width(); })
      .def_property_readonly("height", [](const PyGridMap& g) { return g.map.height(); })
      .def_property_readonly("resolution", [](const PyGridMap& g) { return g.map.resolution(); })
      .def_property_readonly("origin", [](const PyGridMap& g) { return pair(g.map.origin().x(), g.map.origin().y()); })
      .def_property_readonly("source", [](const PyGridMap& g) { return g.map.source(); })
      .def(
          "cells",
          [](const PyGridMap& g) {
            const auto& c = g.map.cells();
            return torch::tensor(std::vector<int64_t>(c.begin(), c.end()), torch::kLong)
                .to(torch::kUInt8)
                .view({g.map.height(), g.map.width()});
          },
          "uint8 [height, width]: the cell states, row 0 the bottom row (the map's y axis up).");
  m.def(
      "load_ros_map", [](const std::string& yaml) { return PyGridMap{envs::load_ros_map(yaml)}; }, py::arg("yaml"),
      "A ROS map_server map (its YAML file naming a PGM or PNG image; docs/design.md#maps).");

  py::class_<PyWorld>(m, "World",
                      "One world: a map, the PoIs with their classes and the robots (docs/design.md#world).")
      .def(py::init([](const py::object& config, uint64_t seed, const std::vector<std::string>& sets,
                       std::optional<PyGridMap> map) {
             auto c = config_of(config, sets);
             const auto options = trainers::read_world_options(c, "world");
             c.check_no_unknown_keys({"world"});
             py::gil_scoped_release release;
             return PyWorld{map ? envs::make_world(map->map, options, seed) : envs::make_world(options, seed)};
           }),
           py::arg("config"), py::arg("seed") = 0, py::arg("sets") = std::vector<std::string>{},
           py::arg("map") = py::none(),
           "The world of a config's `world` section (a YAML path or a dict) from `seed`, on `map` when given.")
      .def_property_readonly("num_objects", [](const PyWorld& w) { return w.world.num_objects(); })
      .def_property_readonly("num_robots", [](const PyWorld& w) { return w.world.num_robots(); })
      .def_property_readonly("distance_scale", [](const PyWorld& w) { return w.world.distance_scale; })
      .def_property_readonly("map", [](const PyWorld& w) { return PyGridMap{w.world.map}; })
      .def_property_readonly("classes",
                             [](const PyWorld& w) {
                               std::vector<std::string> names;
                               for (const auto& c : w.world.classes.classes) names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly("objects",
                             [](const PyWorld& w) {
                               py::list out;
                               for (const auto& o : w.world.objects) out.append(object_dict(w.world, o));
                               return out;
                             })
      .def_property_readonly("robots",
                             [](const PyWorld& w) {
                               py::list out;
                               for (const auto& r : w.world.robots) {
                                 py::dict d;
                                 d["position"] = pair(r.pose.position.x(), r.pose.position.y());
                                 d["heading"] = r.pose.heading;
                                 d["modality"] = envs::modality_name(r.modality);
                                 out.append(d);
                               }
                               return out;
                             })
      .def(
          "render",
          [](const PyWorld& w, int width, const std::string& title) {
            const auto options = envs::RenderOptions().width(width).title(title);
            options.validate(w.world);
            cv::Mat img;
            {
              py::gil_scoped_release release;
              img = envs::render_world(w.world, options);
            }
            return rgb_image(img);
          },
          py::arg("width") = 1000, py::arg("title") = "",
          "The world drawn as m2as render-world draws it: uint8 [H, W, 3], RGB.");
}

void bind_vae(py::module_& m) {
  py::class_<PyM2VAE>(m, "M2VAE", "A frozen M²VAE (docs/design.md#m2vae): encode a subset, fuse, decode.")
      .def(py::init(
               [](const std::vector<std::pair<std::string, int64_t>>& modalities, int64_t latent_dim, uint64_t seed) {
                 std::vector<torch_modules::ModalitySpec> specs;
                 for (const auto& [name, size] : modalities) specs.push_back({name, size});
                 // The weights from `seed`, and torch's global generator left as it was.
                 auto global = at::detail::getDefaultCPUGenerator();
                 const auto saved = global.get_state();
                 torch::manual_seed(seed);
                 torch_modules::M2VAE vae(torch_modules::M2VAEOptions(specs).latent_dim(latent_dim));
                 global.set_state(saved);
                 vae->eval();
                 return PyM2VAE{vae};
               }),
           py::arg("modalities"), py::arg("latent_dim") = 2, py::arg("seed") = 0,
           "An untrained M²VAE of the docs/design.md#m2vae sizes for [(name, size), ...], its weights from `seed` "
           "(torch's global generator is left as it was): for benchmarks and tests.")
      .def_static(
          "load",
          [](const std::string& path) {
            py::gil_scoped_release release;
            auto vae = trainers::VaeCheckpoint::read(path).make_model();
            vae->eval();
            return PyM2VAE{vae};
          },
          py::arg("checkpoint"), "The M²VAE of an `m2as pretrain` checkpoint.")
      .def_property_readonly("modalities", [](const PyM2VAE& v) { return v.vae->modality_names(); })
      .def_property_readonly("sizes",
                             [](const PyM2VAE& v) {
                               std::vector<int64_t> sizes;
                               for (const auto& s : v.vae->options().modalities()) sizes.push_back(s.size);
                               return sizes;
                             })
      .def_property_readonly("latent_dim", [](const PyM2VAE& v) { return v.vae->options().latent_dim(); })
      .def_property_readonly("subsets", [](const PyM2VAE& v) { return v.vae->subset_names(); })
      .def(
          "encode",
          [](PyM2VAE& v, const py::dict& x) {
            const auto M = v.vae->num_modalities();
            std::vector<torch::Tensor> inputs(static_cast<size_t>(M));
            torch_modules::SubsetMask subset = 0;
            for (const auto& [key, value] : x) {
              const auto i = modality_index(v.vae, py::reinterpret_borrow<py::object>(key));
              inputs[static_cast<size_t>(i)] = modality_input(v.vae, i, value);
              subset |= torch_modules::SubsetMask{1} << i;
            }
            if (subset == 0) throw Error("M2VAE.encode: give at least one modality's readings");
            torch_modules::Gaussian g;
            {
              py::gil_scoped_release release;
              torch::NoGradGuard no_grad;
              g = v.vae->encode(subset, inputs);
            }
            return py::make_tuple(g.mu, g.logvar);
          },
          py::arg("readings"),
          "q(z | S) of the modalities given ({name: float [B, D_m]}): (mu, logvar), each [B, D_z].")
      .def(
          "fuse",
          [](PyM2VAE& v, const torch::Tensor& mu, const torch::Tensor& seen, const py::object& modality,
             const py::object& x) {
            const auto i = modality_index(v.vae, modality);
            const auto readings = modality_input(v.vae, i, x);
            torch_modules::Gaussian g;
            {
              py::gil_scoped_release release;
              torch::NoGradGuard no_grad;
              g = v.vae->fuse(mu.to(torch::kFloat), seen.to(torch::kLong), i, readings);
            }
            return py::make_tuple(g.mu, g.logvar);
          },
          py::arg("mu"), py::arg("seen"), py::arg("modality"), py::arg("readings"),
          "In-place fusion (docs/design.md#m2vae): PoIs of means mu [B, D_z], seen by the modalities of the bit "
          "masks seen (int64 [B]), observed by `modality` with readings [B, D_m]: (mu, logvar) after.")
      .def(
          "decode",
          [](PyM2VAE& v, const py::object& modality, const torch::Tensor& z) {
            const auto i = modality_index(v.vae, modality);
            py::gil_scoped_release release;
            torch::NoGradGuard no_grad;
            return v.vae->decode(i, z.to(torch::kFloat));
          },
          py::arg("modality"), py::arg("z"), "The decoder mean of `modality` for z [B, D_z], in [0, 1].");
}

// The joint actions of `p` for its environment's current states (trainers::decide, without the GIL).
torch::Tensor policy_act(PyPolicy& p) {
  if (!p.env->started()) throw Error("policy: reset the environment first");
  py::gil_scoped_release release;
  return trainers::decide(p.env->env(), *p.policy);
}

void bind_policies(py::module_& m) {
  m.def("policy_names", &agents::policy_names, "Every baseline's name (and dqn), in the evaluation tables' order.");
  py::class_<PyPolicy>(m, "Policy", "A registered policy deciding for one environment's robots.")
      .def_property_readonly("name", [](const PyPolicy& p) { return p.policy->name(); })
      .def("act", &policy_act,
           "The joint actions [E·K] for the environment's current states (NOP for robots that do not decide).")
      .def(
          "__call__", [](PyPolicy& p, const py::object&) { return policy_act(p); }, py::arg("obs") = py::none(),
          "act(); obs is not read (the policy reads the environment).");
  m.def(
      "_policy",
      [](const std::string& name, std::shared_ptr<VectorEnv> env, std::optional<uint64_t> seed) {
        auto context = env->run().policy_context();
        if (seed) context.seed(*seed);
        return PyPolicy{env, agents::make_policy(name, context)};
      },
      py::arg("name"), py::arg("env"), py::arg("seed") = py::none());
}

void bind_evaluate(py::module_& m) {
  m.def(
      "_evaluate",
      [](const py::object& fn, const std::string& name, const std::string& checkpoint, const py::object& config,
         const std::string& vae, const std::vector<std::string>& policies, int64_t episodes, const std::string& out,
         const std::string& reference, const std::vector<std::string>& sets) {
        std::unique_ptr<CallablePolicy> mine;
        std::vector<agents::Policy*> extra;
        if (!fn.is_none()) {
          mine = std::make_unique<CallablePolicy>(fn, name);
          extra.push_back(mine.get());
        }
        if (out.empty()) throw Error("evaluate: give out, the folder the evaluation is written to");
        std::string table;
        if (!checkpoint.empty()) {
          if (!config.is_none() || !vae.empty())
            throw Error("evaluate: give a checkpoint, or a config and an M2VAE checkpoint, not both");
          py::gil_scoped_release release;
          table = trainers::run_evaluate(checkpoint, policies, episodes, out, "", sets, reference, extra);
        } else {
          if (config.is_none() || vae.empty())
            throw Error("evaluate: give a trained run's checkpoint, or a config and an M2VAE checkpoint (vae)");
          auto cfg = rl_config_of(config, sets);
          py::gil_scoped_release release;
          table = trainers::run_evaluate_untrained(cfg, vae, policies, extra, episodes, out, reference);
        }
        return table;
      },
      py::arg("policy"), py::arg("name"), py::arg("checkpoint"), py::arg("config"), py::arg("vae"), py::arg("policies"),
      py::arg("episodes"), py::arg("out"), py::arg("reference"), py::arg("sets"));
}

}  // namespace

void bind_models(py::module_& m) {
  bind_world(m);
  bind_vae(m);
  bind_policies(m);
  bind_evaluate(m);
}

}  // namespace m2as::python
