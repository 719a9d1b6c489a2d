// The classes the module's translation units share: the vector environment (bind_env.cpp) and the holders of an M²VAE
// and a world (bind_models.cpp).
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "bindings.h"
#include "m2as/core/error.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/envs/world/world.h"
#include "m2as/trainers/rl/rl_checkpoint.h"

namespace m2as::python {

/// m2as.M2VAE: a frozen M²VAE (the module is shared with the environments made from it).
struct PyM2VAE {
  torch_modules::M2VAE vae;
};

/// m2as.World: one world (a copy; what an environment's world(e) or make_world gives).
struct PyWorld {
  envs::World world;
};

/// The perceived environment's E worlds as a vector environment (docs/python.md#perceived-env). World e's k-th episode
/// plays seed training_episode_seed(seed, k, e, E) (the episodes of `m2as train`), or first + e + k · E after
/// reset(options={"first_episode": first}) (the episodes of `m2as evaluate` from that seed, E at a time).
class VectorEnv {
 public:
  VectorEnv(std::shared_ptr<const trainers::TrainedRun> run, int num_envs, uint64_t seed, bool autoreset,
            bool belief_gains);
  /// (obs, info) of every world's first episode (from `seed` or options["first_episode"]).
  py::tuple reset(std::optional<uint64_t> seed, const py::object& options);
  /// (obs, team reward [E], terminated [E], truncated [E], info) of one joint action.
  py::tuple step(const py::object& actions);
  /// The joint actions of a Python callable for the robots that decide now (trainers::decide).
  torch::Tensor decide(const py::object& fn, const std::string& name);
  /// The blocks of the policy state: field, width per slot, first column, columns.
  py::list layout() const;
  /// World e's final classes: the class belief's arg max, else the joint classifier's on the means; −1 without either.
  torch::Tensor final_classes(int e) const;
  /// World e's true classes (privileged).
  torch::Tensor true_classes(int e) const;

  int num_envs() const { return env_.num_envs(); }
  int check_world(int e) const {
    if (e < 0 || e >= num_envs())
      throw Error("world " + std::to_string(e) + " is not in [0, " + std::to_string(num_envs()) + ")");
    return e;
  }
  const std::vector<uint64_t>& episode_seeds() const { return episode_seed_; }
  envs::PerceivedEnv& env() { return env_; }
  const envs::PerceivedEnv& env() const { return env_; }
  const trainers::TrainedRun& run() const { return *run_; }
  bool started() const { return started_; }

 private:
  uint64_t next_seed(int e);
  py::dict obs() const;
  void candidate_info(py::dict& info);

  std::shared_ptr<const trainers::TrainedRun> run_;
  envs::PerceivedEnv env_;
  uint64_t seed_ = 0, first_episode_ = 0;
  bool block_ = false, autoreset_ = true, belief_gains_ = false, started_ = false;
  std::vector<int64_t> episode_;        // per world: episodes begun since the last seeding
  std::vector<bool> pending_;           // per world: its episode ended in the last step (autoreset in the next)
  std::vector<uint64_t> episode_seed_;  // per world: the seed of its current episode
};

}  // namespace m2as::python
