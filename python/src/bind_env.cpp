// m2as.PerceivedEnv (docs/python.md#perceived-env): the perceived environment's E worlds as one Gymnasium-style vector
// environment whose rows are the E · K robots. Episode seeds are the trainer's (docs/design.md#episode-blocks), so a
// Python loop plays the episodes `m2as train` and `m2as evaluate` play; autoreset is Gymnasium 1.0's next-step mode.
// The GIL is released while C++ builds worlds, steps and decides.
#include <fmt/format.h>

#include <chrono>
#include <memory>
#include <optional>

#include "bindings.h"
#include "m2as/core/error.h"
#include "m2as/envs/world/modality.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/train.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "vector_env.h"

namespace m2as::python {

namespace {

const char* field_name(envs::StateLayout::Field f) {
  using F = envs::StateLayout::Field;
  switch (f) {
    case F::kMean:
      return "mean";
    case F::kDistance:
      return "distance";
    case F::kSigma:
      return "sigma";
    case F::kVisits:
      return "visits";
    case F::kEntropy:
      return "entropy";
    case F::kClaims:
      return "claims";
    case F::kLegs:
      return "legs";
  }
  return "?";
}

// The joint actions of a step: an integer tensor of E · K entries ([E · K] or [E, K]), as int64 [E · K].
torch::Tensor joint_actions(const py::object& value, int E, int K) {
  torch::Tensor a;
  try {
    a = as_tensor(value);
  } catch (const py::error_already_set& e) {
    throw Error(fmt::format("step: actions must be {} integers (one per robot row), not {}", E * K,
                            py::str(py::type::of(value).attr("__name__")).cast<std::string>()));
  }
  const bool shape_ok = (a.dim() == 1 && a.size(0) == E * K) || (a.dim() == 2 && a.size(0) == E && a.size(1) == K);
  if (!shape_ok)
    throw Error(fmt::format("step: actions must have shape [{}] (E · K = {} worlds × {} robots) or [{}, {}], not {}",
                            E * K, E, K, E, K, fmt::format("[{}]", fmt::join(a.sizes(), ", "))));
  if (a.is_floating_point() || a.is_complex() || a.scalar_type() == torch::kBool)
    throw Error(fmt::format("step: actions must be integers, not {}", std::string(a.dtype().name())));
  return a.reshape({E * K}).to(torch::kLong).contiguous();
}

// BM_PerceivedEnvJointStep's loop on `env` (bench/bench_perceived_env.cpp): every robot to its nearest open PoI, worlds
// with nothing left reset (to episodes first_episode, … on) outside the timed part; `steps` timed joint steps from a
// reset. The timed seconds; first_episode is advanced past the episodes begun.
double native_joint_steps(envs::PerceivedEnv& env, int64_t steps, uint64_t& first_episode) {
  const int E = env.num_envs(), K = env.num_robots(), I = env.num_candidates();
  auto reset = [&] {
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = first_episode + static_cast<uint64_t>(e);
    first_episode += static_cast<uint64_t>(E);
    env.reset_all(seeds);
  };
  double seconds = 0;
  reset();
  for (int64_t n = 0; n < steps;) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto can = env.batch().mask.select(1, 0) & env.batch().active;
    const auto actions = torch::where(can, torch::zeros({E * K}, torch::kLong), torch::full({E * K}, I, torch::kLong));
    if (!can.view({E, K}).all(1).all().item<bool>()) {
      reset();
      continue;
    }
    auto r = env.step(actions);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++n;
  }
  return seconds;
}

}  // namespace

VectorEnv::VectorEnv(std::shared_ptr<const trainers::TrainedRun> run, int num_envs, uint64_t seed, bool autoreset,
                     bool belief_gains)
    : run_(std::move(run)),
      env_(run_->make_env(num_envs)),
      seed_(seed),
      autoreset_(autoreset),
      belief_gains_(belief_gains),
      episode_(num_envs, 0),
      pending_(num_envs, false),
      episode_seed_(num_envs, 0) {}

uint64_t VectorEnv::next_seed(int e) {
  const int64_t k = episode_[e]++;
  const int E = num_envs();
  return block_ ? first_episode_ + static_cast<uint64_t>(e) + static_cast<uint64_t>(k) * static_cast<uint64_t>(E)
                : trainers::training_episode_seed(seed_, k, e, E);
}

py::dict VectorEnv::obs() const {
  // Copies (a few kB): a caller that writes into its observations must not change what the worlds check and read.
  const auto& b = env_.batch();
  py::dict o;
  o["state"] = b.state.clone();
  o["mask"] = b.mask.clone();
  o["head"] = b.head.clone();
  o["active"] = b.active.clone();
  return o;
}

void VectorEnv::candidate_info(py::dict& info) {
  const auto& b = env_.batch();
  info["candidate_object"] = b.candidate_object;
  info["candidate_visits"] = b.candidate_visits;
  info["candidate_distance"] = b.candidate_distance;
  info["seed"] = torch::tensor(std::vector<int64_t>(episode_seed_.begin(), episode_seed_.end()), torch::kLong);
  if (belief_gains_) {
    torch::Tensor g;
    {
      py::gil_scoped_release release;
      g = env_.expected_gains(envs::GainEstimate::kBelief, /*draws=*/1);
    }
    info["belief_gain"] = g;
  }
}

py::tuple VectorEnv::reset(std::optional<uint64_t> seed, const py::object& options) {
  std::optional<uint64_t> first;
  if (!options.is_none()) {  // checked whole before anything changes
    if (!py::isinstance<py::dict>(options)) throw Error("reset: options must be a dict, e.g. {'first_episode': s}");
    for (const auto& [key, value] : options.cast<py::dict>()) {
      const auto name = py::str(key).cast<std::string>();
      if (name != "first_episode") throw Error(fmt::format("reset: unknown option '{}' (known: first_episode)", name));
      if (!py::isinstance<py::int_>(value) || value.cast<py::int_>() < py::int_(0))
        throw Error("reset: options['first_episode'] must be a seed, an integer >= 0");
      first = value.cast<uint64_t>();
    }
    if (first && seed) throw Error("reset: give a seed (training episodes) or options['first_episode'], not both");
  }
  if (first) {
    block_ = true;
    first_episode_ = *first;
    std::fill(episode_.begin(), episode_.end(), 0);
  }
  if (seed) {
    block_ = false;
    seed_ = *seed;
    std::fill(episode_.begin(), episode_.end(), 0);
  }
  const int E = num_envs();
  for (int e = 0; e < E; ++e) episode_seed_[e] = next_seed(e);
  {
    py::gil_scoped_release release;
    env_.reset_all(episode_seed_);
  }
  std::fill(pending_.begin(), pending_.end(), false);
  started_ = true;
  py::dict info;
  candidate_info(info);
  return py::make_tuple(obs(), info);
}

torch::Tensor VectorEnv::final_classes(int e) const {
  const int N = env_.num_objects();
  const auto belief = env_.class_log_belief(e);
  if (belief.defined()) return belief.argmax(1).to(torch::kLong);
  if (run_->classifier.means().defined()) return run_->classifier.predict(env_.mu(e)).to(torch::kLong);
  return torch::full({N}, -1, torch::kLong);
}

torch::Tensor VectorEnv::true_classes(int e) const {
  std::vector<int64_t> c;
  for (const auto& o : env_.world(e).objects) c.push_back(o.class_id);
  return torch::tensor(c, torch::kLong);
}

py::tuple VectorEnv::step(const py::object& actions_in) {
  if (!started_) throw Error("step: call reset() first");
  const int E = num_envs(), K = env_.num_robots(), N = env_.num_objects();
  auto actions = joint_actions(actions_in, E, K);
  const auto& b = env_.batch();
  // Only the robots that decide are checked (the entries of idle robots and finished worlds are ignored), before
  // anything moves, so a bad action leaves the worlds as they were.
  check_actions_valid(actions, b.mask, b.active, "step", [&](int64_t r) {
    return fmt::format("row {} (world {}, robot {} of modality {})", r, r / K, r % K,
                       env_.vae()->modality_names().at(env_.head_of(static_cast<int>(r % K))));
  });
  std::vector<bool> was_done(E);
  for (int e = 0; e < E; ++e) was_done[e] = env_.done(e);
  envs::StepResult r;
  std::vector<int> restarted;
  {
    py::gil_scoped_release release;
    r = env_.step(actions);
  }
  auto terminated = torch::zeros({E}, torch::kBool), truncated = torch::zeros({E}, torch::kBool);
  auto final = torch::zeros({E}, torch::kBool), began = torch::zeros({E}, torch::kBool);
  auto ep_return = torch::full({E}, std::nan(""), torch::kDouble),
       path = torch::full({E}, std::nan(""), torch::kDouble);
  auto accuracy = torch::full({E}, std::nan(""), torch::kDouble);
  auto length = torch::zeros({E}, torch::kLong), observations = torch::zeros({E}, torch::kLong);
  auto final_class = torch::full({E, N}, -1, torch::kLong), true_class = torch::full({E, N}, -1, torch::kLong);
  auto term_a = terminated.accessor<bool, 1>(), trunc_a = truncated.accessor<bool, 1>();
  auto final_a = final.accessor<bool, 1>(), began_a = began.accessor<bool, 1>();
  auto return_a = ep_return.accessor<double, 1>(), path_a = path.accessor<double, 1>();
  auto accuracy_a = accuracy.accessor<double, 1>();
  auto length_a = length.accessor<int64_t, 1>(), observations_a = observations.accessor<int64_t, 1>();
  const auto done = r.done.contiguous();
  const bool* done_p = done.data_ptr<bool>();
  for (int e = 0; e < E; ++e) {
    if (was_done[e]) {
      if (!(autoreset_ && pending_[e])) term_a[e] = true;  // still over (no autoreset)
      continue;
    }
    if (!done_p[e]) continue;
    const auto& s = env_.stats(e);
    const bool cut = s.steps >= env_.max_steps();
    (cut ? trunc_a[e] : term_a[e]) = true;
    final_a[e] = true;
    return_a[e] = s.team_return;
    path_a[e] = s.path_length;
    length_a[e] = s.steps;
    observations_a[e] = s.observations;
    const auto fc = final_classes(e), tc = true_classes(e);
    final_class[e] = fc;
    true_class[e] = tc;
    if (fc.min().item<int64_t>() >= 0) accuracy_a[e] = (fc == tc).to(torch::kDouble).mean().item<double>();
  }
  // Next-step autoreset: a world whose episode ended in the step before starts its next one now (its action was
  // ignored, its reward is 0).
  for (int e = 0; e < E; ++e)
    if (autoreset_ && pending_[e]) restarted.push_back(e);
  if (!restarted.empty()) {
    py::gil_scoped_release release;
    for (int e : restarted) {
      episode_seed_[e] = next_seed(e);
      env_.reset(e, episode_seed_[e]);
    }
  }
  for (int e : restarted) began_a[e] = true;
  for (int e = 0; e < E; ++e) pending_[e] = final_a[e];
  py::dict info;
  info["robot_reward"] = r.robot_reward;
  info["kl"] = r.kl;
  info["class_information"] = r.class_information;
  info["distance"] = r.distance;
  info["travel_cost"] = r.travel_cost;
  info["robot_done"] = r.robot_done;
  info["readings"] = r.readings;
  if (r.difference_reward.defined()) info["difference_reward"] = r.difference_reward;
  info["reset"] = began;
  info["final"] = final;
  info["episode_return"] = ep_return;
  info["episode_length"] = length;
  info["path_length"] = path;
  info["observations"] = observations;
  info["accuracy"] = accuracy;
  info["final_class"] = final_class;
  info["true_class"] = true_class;
  candidate_info(info);
  return py::make_tuple(obs(), r.team_reward, terminated, truncated, info);
}

torch::Tensor VectorEnv::decide(const py::object& fn, const std::string& name) {
  if (!started_) throw Error("decide: call reset() first");
  CallablePolicy policy(fn, name);
  py::gil_scoped_release release;
  return trainers::decide(env_, policy);
}

py::list VectorEnv::layout() const {
  py::list out;
  for (const auto& block : env_.layout().blocks()) {
    py::dict d;
    d["field"] = field_name(block.field);
    d["width"] = block.width;
    d["start"] = block.start;
    d["columns"] = block.width * env_.num_candidates();
    out.append(d);
  }
  return out;
}

namespace {

// The M²VAE of `vae` (a checkpoint's path, with the class belief fit on its pretraining data, or an m2as.M2VAE) and
// `config` as the run an environment is made of.
std::shared_ptr<trainers::TrainedRun> run_of(const py::object& config, const py::object& vae,
                                             const std::vector<std::string>& sets) {
  auto cfg = rl_config_of(config, sets);
  if (py::isinstance<PyM2VAE>(vae)) {
    auto run = std::make_shared<trainers::TrainedRun>();
    run->config = cfg;
    run->vae = vae.cast<PyM2VAE&>().vae;
    return run;
  }
  if (!py::isinstance<py::str>(vae) && !py::hasattr(vae, "__fspath__"))
    throw Error("PerceivedEnv: vae must be an M2VAE checkpoint's path or an m2as.M2VAE");
  const auto path = py::module_::import("os").attr("fspath")(vae).cast<std::string>();
  py::gil_scoped_release release;
  return std::make_shared<trainers::TrainedRun>(trainers::untrained_run(cfg, path));
}

}  // namespace

void bind_env(py::module_& m) {
  m.attr("FIRST_VALIDATION_SEED") = trainers::kFirstValidationSeed;
  m.attr("FIRST_TEST_SEED") = trainers::kFirstTestSeed;
  m.def("training_episode_seed", &trainers::training_episode_seed, py::arg("seed"), py::arg("round"), py::arg("world"),
        py::arg("worlds"),
        "The seed of training world `world` of `worlds` in round `round` of a run of seed `seed` (what m2as train "
        "plays; docs/design.md#episode-blocks).");

  py::class_<VectorEnv, std::shared_ptr<VectorEnv>>(m, "_PerceivedEnv")
      .def(py::init([](const py::object& config, const py::object& vae, int num_envs, std::optional<uint64_t> seed,
                       const std::vector<std::string>& sets, bool autoreset, bool belief_gains) {
             if (num_envs < 1) throw Error(fmt::format("PerceivedEnv: num_envs must be at least 1, not {}", num_envs));
             auto run = run_of(config, vae, sets);
             const uint64_t s = seed.value_or(run->config.seed);
             py::gil_scoped_release release;
             return std::make_shared<VectorEnv>(run, num_envs, s, autoreset, belief_gains);
           }),
           py::arg("config"), py::arg("vae"), py::arg("num_envs") = 16, py::arg("seed") = py::none(),
           py::arg("sets") = std::vector<std::string>{}, py::arg("autoreset") = true, py::arg("belief_gains") = false)
      .def_static(
          "_from_checkpoint",
          [](const std::string& checkpoint, int num_envs, std::optional<uint64_t> seed,
             const std::vector<std::string>& sets, bool autoreset, bool belief_gains) {
            if (num_envs < 1) throw Error(fmt::format("PerceivedEnv: num_envs must be at least 1, not {}", num_envs));
            py::gil_scoped_release release;
            const auto ck = trainers::RLCheckpoint::read(checkpoint);
            auto run = std::make_shared<trainers::TrainedRun>(ck.restore(sets));
            const uint64_t s = seed.value_or(run->config.seed);
            return std::make_shared<VectorEnv>(run, num_envs, s, autoreset, belief_gains);
          },
          py::arg("checkpoint"), py::arg("num_envs") = 16, py::arg("seed") = py::none(),
          py::arg("sets") = std::vector<std::string>{}, py::arg("autoreset") = true, py::arg("belief_gains") = false)
      .def("reset", &VectorEnv::reset, py::arg("seed") = py::none(), py::arg("options") = py::none())
      .def("step", &VectorEnv::step, py::arg("actions"))
      .def("decide", &VectorEnv::decide, py::arg("policy"), py::arg("name") = "python",
           "The joint actions [E·K] of a Python policy for the robots that decide now: policy({'state', 'head', "
           "'mask'}) of the deciding rows returns their actions; the robots in turn with decide_in_turn, each state "
           "holding the claims of the robots before it. NOP for every other row.")
      .def(
          "claimed_states",
          [](const VectorEnv& v, const torch::Tensor& rows, const torch::Tensor& joint) {
            return v.env().claimed_states(rows, joint);
          },
          py::arg("rows"), py::arg("joint"))
      .def(
          "expected_gains",
          [](VectorEnv& v, const std::string& estimate, uint64_t draws, int lattice) {
            const auto e = parse_enum<envs::GainEstimate>(estimate, "expected_gains: estimate");
            py::gil_scoped_release release;
            return v.env().expected_gains(e, draws, lattice);
          },
          py::arg("estimate") = "belief", py::arg("draws") = 1, py::arg("lattice") = 0)
      .def("tour_lengths", [](const VectorEnv& v) { return v.env().tour_lengths(); })
      .def("candidate_legs", [](const VectorEnv& v) { return v.env().candidate_legs(); })
      .def(
          "mu", [](const VectorEnv& v, int e) { return v.env().mu(v.check_world(e)); }, py::arg("world"))
      .def(
          "logvar", [](const VectorEnv& v, int e) { return v.env().logvar(v.check_world(e)); }, py::arg("world"))
      .def(
          "class_log_belief", [](const VectorEnv& v, int e) { return v.env().class_log_belief(v.check_world(e)); },
          py::arg("world"))
      .def(
          "true_classes", [](const VectorEnv& v, int e) { return v.true_classes(v.check_world(e)); }, py::arg("world"))
      .def(
          "world", [](const VectorEnv& v, int e) { return PyWorld{v.env().world(v.check_world(e))}; }, py::arg("world"))
      .def(
          "_native_joint_steps",
          [](VectorEnv& v, int64_t steps, uint64_t first_episode) {
            // bench/python/env_step.py's reference: BM_PerceivedEnvJointStep's loop in C++ on this environment (every
            // robot to its nearest open PoI; worlds with nothing left reset outside the timed part). Returns the
            // timed seconds and the first episode seed after the last reset.
            double seconds = 0;
            {
              py::gil_scoped_release release;
              seconds = native_joint_steps(v.env(), steps, first_episode);
            }
            return py::make_tuple(seconds, first_episode);
          },
          py::arg("steps"), py::arg("first_episode"))
      .def("layout", &VectorEnv::layout)
      .def_property_readonly("num_envs", &VectorEnv::num_envs)
      .def_property_readonly("num_robots", [](const VectorEnv& v) { return v.env().num_robots(); })
      .def_property_readonly("num_objects", [](const VectorEnv& v) { return v.env().num_objects(); })
      .def_property_readonly("num_candidates", [](const VectorEnv& v) { return v.env().num_candidates(); })
      .def_property_readonly("num_actions", [](const VectorEnv& v) { return v.env().num_actions(); })
      .def_property_readonly("state_dim", [](const VectorEnv& v) { return v.env().state_dim(); })
      .def_property_readonly("latent_dim", [](const VectorEnv& v) { return v.env().latent_dim(); })
      .def_property_readonly("max_steps", [](const VectorEnv& v) { return v.env().max_steps(); })
      .def_property_readonly("reading_width", [](const VectorEnv& v) { return v.env().reading_width(); })
      .def_property_readonly("decide_in_turn", [](const VectorEnv& v) { return v.env().options().decide_in_turn(); })
      .def_property_readonly("modalities",
                             [](const VectorEnv& v) {
                               std::vector<std::string> names;
                               for (int k = 0; k < v.env().num_robots(); ++k)
                                 names.push_back(v.env().vae()->modality_names().at(v.env().head_of(k)));
                               return names;
                             })
      .def_property_readonly("config_yaml", [](const VectorEnv& v) { return v.run().config.resolved_yaml; })
      .def_property_readonly("seeds", [](const VectorEnv& v) { return v.episode_seeds(); })
      .def_property_readonly("vae", [](const VectorEnv& v) { return PyM2VAE{v.env().vae()}; });
}

}  // namespace m2as::python
