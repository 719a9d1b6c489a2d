"""m2as from Python: the perceived environment, the world, the M²VAE, the baselines and the evaluation.

The C++ library's own objects, stepped at native speed; tensors cross without a copy (docs/python.md).

    import m2as
    env = m2as.PerceivedEnv("configs/class_kl.yaml", "runs/default/vae-env/checkpoint.pt", num_envs=16)
    obs, info = env.reset(seed=1)
    greedy = m2as.policy("greedy_stop", env)
    obs, reward, terminated, truncated, info = env.step(greedy.act())
"""
import json
import os

import torch  # noqa: F401  (torch's Python types must be registered before the module's tensors cross)

from . import _m2as
from ._m2as import (  # noqa: F401
    FIRST_TEST_SEED,
    FIRST_VALIDATION_SEED,
    M2VAE,
    Error,
    GridMap,
    Policy,
    World,
    __version__,
    keep_freed_memory,
    load_ros_map,
    policy_names,
    training_episode_seed,
)

__all__ = [
    "PerceivedEnv", "World", "GridMap", "M2VAE", "Policy", "Error", "Box", "Discrete", "MultiDiscrete", "policy",
    "evaluate", "load_ros_map", "policy_names", "keep_freed_memory", "training_episode_seed",
    "FIRST_VALIDATION_SEED", "FIRST_TEST_SEED",
]


class Box:
    """Gymnasium's Box in shape only (Debian ships no Gymnasium): values of `dtype` in [low, high], of `shape`."""

    def __init__(self, low, high, shape, dtype):
        self.low, self.high, self.shape, self.dtype = low, high, tuple(shape), dtype

    def contains(self, x):
        x = torch.as_tensor(x)
        return tuple(x.shape) == self.shape and x.dtype == self.dtype and bool(((x >= self.low) & (x <= self.high)).all())

    def __repr__(self):
        return f"Box({self.low}, {self.high}, {self.shape}, {self.dtype})"


class Discrete:
    """Gymnasium's Discrete: an integer in [0, n)."""

    def __init__(self, n):
        self.n, self.shape, self.dtype = int(n), (), torch.int64

    def contains(self, x):
        return 0 <= int(x) < self.n

    def __repr__(self):
        return f"Discrete({self.n})"


class MultiDiscrete:
    """Gymnasium's MultiDiscrete: one integer in [0, nvec[i]) per entry."""

    def __init__(self, nvec):
        self.nvec = torch.as_tensor(nvec, dtype=torch.int64)
        self.shape, self.dtype = tuple(self.nvec.shape), torch.int64

    def contains(self, x):
        x = torch.as_tensor(x)
        return tuple(x.shape) == self.shape and bool(((x >= 0) & (x < self.nvec)).all())

    def sample(self, generator=None):
        return (torch.rand(self.shape, generator=generator) * self.nvec).long()

    def __repr__(self):
        return f"MultiDiscrete({self.nvec.tolist()})"


class PerceivedEnv:
    """The perceived environment's E worlds as one vector environment in Gymnasium's shape (docs/python.md).

    Its rows are the E · K robots (row = world · K + robot). `config` is an RL config (`m2as train`'s: a YAML path or a
    dict) and `vae` an `m2as pretrain` checkpoint (the class belief is fit on its pretraining data, as `m2as train`
    does) or an m2as.M2VAE (no class belief then). `seed` is the run seed whose training episodes the worlds play
    (default: the config's `seed`); reset(options={"first_episode": s}) plays the evaluation's episodes s, s + 1, ….
    With `autoreset`, a world whose episode ended is reset in the next step (Gymnasium 1.0's next-step mode: that
    step ignores its actions, pays 0 and sets info["reset"]). With `belief_gains`, info["belief_gain"] holds every
    candidate's expected information gain under the agent's belief.

        reset(seed=None, options=None) -> obs, info
        step(actions [E·K] int) -> obs, reward [E], terminated [E], truncated [E], info

    obs: {"state": float [E·K, S], "mask": bool [E·K, A], "head": int64 [E·K], "active": bool [E·K]}.
    """

    metadata = {"autoreset_mode": "next_step"}

    def __init__(self, config, vae, num_envs=16, seed=None, sets=(), autoreset=True, belief_gains=False, *,
                 _native=None):
        self._env = _native if _native is not None else _m2as._PerceivedEnv(
            config, vae, num_envs, seed, list(sets), autoreset, belief_gains)
        e = self._env
        rows = e.num_envs * e.num_robots
        self.single_observation_space = {
            "state": Box(-float("inf"), float("inf"), (e.state_dim,), torch.float32),
            "mask": Box(0, 1, (e.num_actions,), torch.bool),
            "head": Discrete(len(e.vae.modalities)),
            "active": Box(0, 1, (), torch.bool),
        }
        self.observation_space = {
            "state": Box(-float("inf"), float("inf"), (rows, e.state_dim), torch.float32),
            "mask": Box(0, 1, (rows, e.num_actions), torch.bool),
            "head": MultiDiscrete([len(e.vae.modalities)] * rows),
            "active": Box(0, 1, (rows,), torch.bool),
        }
        self.single_action_space = Discrete(e.num_actions)
        self.action_space = MultiDiscrete([e.num_actions] * rows)

    @classmethod
    def from_checkpoint(cls, checkpoint, num_envs=16, seed=None, sets=(), autoreset=True, belief_gains=False):
        """The environment of a trained run (`m2as train`'s checkpoint.pt): its config, M²VAE and class belief;
        `sets` override its world.*, env.* and evaluate.* keys as `m2as evaluate --set` does."""
        native = _m2as._PerceivedEnv._from_checkpoint(os.fspath(checkpoint), num_envs, seed, list(sets), autoreset,
                                                      belief_gains)
        return cls(None, None, _native=native)

    def reset(self, seed=None, options=None):
        return self._env.reset(seed, options)

    def step(self, actions):
        return self._env.step(actions)

    def close(self):
        pass

    def __getattr__(self, name):
        return getattr(self._env, name)

    def __repr__(self):
        e = self._env
        return (f"PerceivedEnv({e.num_envs} worlds × {e.num_robots} robots ({', '.join(e.modalities)}), "
                f"state {e.state_dim}, actions {e.num_actions})")


def policy(name, env, seed=None):
    """The registered policy `name` (m2as.policy_names(): the baselines, and dqn for an environment made
    from_checkpoint) deciding for `env`'s robots: policy.act() gives the joint actions of env's current states."""
    return _m2as._policy(name, env._env, seed)


def evaluate(policy=None, *, out, name="python", checkpoint=None, config=None, vae=None, policies=(), episodes=0,
             reference=None, sets=()):
    """`m2as evaluate`'s evaluation with a Python policy among the policies: `policy({"state", "head", "mask"})`
    returns the actions of the deciding rows (each valid under its mask), and plays under `name` beside `policies`
    (registry names) on the same episodes. Give a trained run's `checkpoint` (as `m2as evaluate --checkpoint`), or an
    RL `config` and an M²VAE checkpoint `vae` (without dqn). Writes evaluation.json, evaluation.md and
    evaluation_episodes.csv into `out` and returns evaluation.json's content with the tables under "table". The
    reference of the paired differences is `reference`, else dqn when played, else the Python policy."""
    if policy is not None and not callable(policy):
        raise TypeError("evaluate: policy must be a callable taking {'state', 'head', 'mask'}")
    if reference is None and policy is not None and "dqn" not in policies:
        reference = name
    table = _m2as._evaluate(policy, name, os.fspath(checkpoint) if checkpoint is not None else "", config,
                            os.fspath(vae) if vae is not None else "", list(policies), int(episodes), os.fspath(out),
                            reference or "", list(sets))
    with open(os.path.join(os.fspath(out), "evaluation.json")) as f:
        result = json.load(f)
    result["table"] = table
    return result
