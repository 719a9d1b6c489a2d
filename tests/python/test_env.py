"""m2as.PerceivedEnv: shapes and dtypes, the trainer's seeds, next-step autoreset, the same episodes as `m2as evaluate`,
clear errors that leave the worlds as they were, bounded memory over many resets, separate environments on threads."""
import csv
import json
import math
import threading

import pytest
import torch

import m2as
from conftest import CONFIG, run_cli, thread_share_during

SPEC = [("camera", 96), ("lidar", 64), ("proximity", 64)]


def untrained_env(num_envs=4, **kw):
    return m2as.PerceivedEnv({"seed": 3}, m2as.M2VAE(SPEC, seed=0), num_envs=num_envs, **kw)


def sweep(obs):
    """sweep: action 0 (the nearest PoI its modality has not seen) where it is valid, NOP elsewhere."""
    nop = obs["mask"].shape[1] - 1
    return torch.where(obs["mask"][:, 0], torch.zeros_like(obs["head"]), torch.full_like(obs["head"], nop))


def test_reset_and_step_give_documented_shapes_and_dtypes():
    env = untrained_env(num_envs=4)
    E, K, S, A, I = 4, env.num_robots, env.state_dim, env.num_actions, env.num_candidates
    assert (K, I, A) == (3, 4, 5)
    obs, info = env.reset(seed=7)
    assert set(obs) == {"state", "mask", "head", "active"}
    assert obs["state"].shape == (E * K, S) and obs["state"].dtype == torch.float32
    assert obs["mask"].shape == (E * K, A) and obs["mask"].dtype == torch.bool
    assert obs["head"].tolist() == [0, 1, 2] * E
    assert obs["active"].all() and obs["mask"][:, A - 1].all()  # NOP is always valid for an active robot
    assert info["candidate_object"].shape == (E * K, I) and info["candidate_object"].dtype == torch.int64
    for space, key in ((env.observation_space, "state"), (env.observation_space, "mask")):
        assert space[key].contains(obs[key])
    assert env.action_space.shape == (E * K,) and env.single_action_space.n == A
    obs, reward, terminated, truncated, info = env.step(sweep(obs))
    assert reward.shape == (E,) and reward.dtype == torch.float32
    assert terminated.dtype == torch.bool and truncated.shape == (E,)
    for key in ("robot_reward", "kl", "class_information", "distance", "travel_cost", "robot_done"):
        assert info[key].shape == (E * K,), key
    assert info["readings"].shape == (E * K, env.reading_width)
    assert info["episode_return"].isnan().all() and not info["final"].any()
    blocks = env.layout()
    assert [b["field"] for b in blocks] == ["mean", "distance"] and sum(b["columns"] for b in blocks) == S


def test_worlds_play_the_trainers_episode_seeds_and_the_same_seed_the_same_episodes():
    env = untrained_env(num_envs=3)
    _, info = env.reset(seed=5)
    assert info["seed"].tolist() == [m2as.training_episode_seed(5, 0, e, 3) for e in range(3)]
    _, info = env.reset(options={"first_episode": m2as.FIRST_TEST_SEED})
    assert info["seed"].tolist() == [m2as.FIRST_TEST_SEED + e for e in range(3)]

    def play(seed):
        env = untrained_env(num_envs=3)
        obs, _ = env.reset(seed=seed)
        states, rewards = [obs["state"]], []
        for _ in range(6):
            obs, r, *_ = env.step(sweep(obs))
            states.append(obs["state"])
            rewards.append(r)
        return torch.stack(states), torch.stack(rewards)

    a, b, c = play(11), play(11), play(12)
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    assert not torch.equal(a[0], c[0])


def test_autoreset_starts_the_next_episode_one_step_after_the_end():
    env = untrained_env(num_envs=2)
    obs, info = env.reset(seed=1)
    seeds = info["seed"].tolist()
    ended = None
    for _ in range(3 * env.max_steps):
        obs, reward, terminated, truncated, info = env.step(sweep(obs))
        if ended is not None:
            break
        if info["final"].any():
            ended = int(info["final"].nonzero()[0])
            assert terminated[ended] or truncated[ended]
            assert info["episode_return"][ended].isfinite() and info["episode_length"][ended] > 0
            assert not obs["active"][ended * 3:(ended + 1) * 3].any()  # the terminal observation: nobody decides
    assert ended is not None, "no episode ended"
    # The step after: that world began its next episode (actions ignored, reward 0), its next training seed.
    assert info["reset"][ended] and reward[ended] == 0 and not terminated[ended]
    assert obs["active"][ended * 3:(ended + 1) * 3].all()
    assert info["seed"][ended] == m2as.training_episode_seed(1, 1, ended, 2) != seeds[ended]


def test_without_autoreset_a_finished_world_stays_finished():
    env = untrained_env(num_envs=1, autoreset=False)
    obs, _ = env.reset(seed=2)
    for _ in range(env.max_steps + 1):
        obs, reward, terminated, truncated, info = env.step(sweep(obs))
    assert terminated[0] or truncated[0]
    obs, reward, terminated, _, info = env.step(sweep(obs))
    assert terminated[0] and reward[0] == 0 and not info["reset"][0]


def test_the_same_episodes_as_m2as_evaluate(trained, tmp_root):
    """nearest and greedy_stop through the module on the evaluation's seeds: every episode's return, path,
    observations and accuracy equal `m2as evaluate`'s per-episode CSV."""
    out = tmp_root / "eval_same"
    run_cli("evaluate", "--checkpoint", trained / "checkpoint.pt", "--policies", "nearest,greedy_stop",
            "--episodes", 20, "--out", out)
    split = json.load(open(out / "evaluation.json"))["split"]
    rows = list(csv.DictReader(open(out / "evaluation_episodes.csv")))
    env = m2as.PerceivedEnv.from_checkpoint(trained / "checkpoint.pt", num_envs=20, autoreset=False)
    for name in ("nearest", "greedy_stop"):
        policy = m2as.policy(name, env)
        obs, info = env.reset(options={"first_episode": split["first_seed"]})
        done = torch.zeros(20, dtype=torch.bool)
        got = {}
        while not done.all():
            obs, reward, terminated, truncated, info = env.step(policy.act())
            for e in info["final"].nonzero().flatten().tolist():
                got[int(info["seed"][e])] = {k: float(info[k][e]) for k in
                                             ("episode_return", "path_length", "observations", "accuracy")}
            done |= terminated | truncated
        mine = [r for r in rows if r["policy"] == name]
        assert len(mine) == 20 and set(got) == {int(r["seed"]) for r in mine}
        for r in mine:
            g = got[int(r["seed"])]
            assert g["episode_return"] == pytest.approx(float(r["team_return"]), rel=1e-6, abs=1e-9), (name, r["seed"])
            assert g["path_length"] == pytest.approx(float(r["path_length"]), rel=1e-9), (name, r["seed"])
            assert g["observations"] == float(r["observations"]), (name, r["seed"])
            assert g["accuracy"] == pytest.approx(float(r["accuracy"]), abs=1e-12), (name, r["seed"])


def test_bad_actions_raise_a_clear_error_and_leave_the_worlds_as_they_were():
    env, twin = untrained_env(num_envs=2), untrained_env(num_envs=2)
    obs, _ = env.reset(seed=4)
    twin.reset(seed=4)
    with pytest.raises(m2as.Error, match=r"step: actions must have shape \[6\] \(E · K = 2 worlds × 3 robots\)"):
        env.step(torch.zeros(5, dtype=torch.long))
    with pytest.raises(m2as.Error, match="step: actions must be integers"):
        env.step(torch.zeros(6))
    obs, *_ = env.step(sweep(obs))
    twin.step(sweep(twin.reset(seed=4)[0]))
    # An action the mask forbids: in a world of 3 PoIs the 4th candidate slot (action 3) is always padding.
    small = m2as.PerceivedEnv({"seed": 3, "world": {"objects": {"count": 3}}}, m2as.M2VAE(SPEC, seed=0), num_envs=2)
    small_obs, _ = small.reset(seed=4)
    assert not small_obs["mask"][:, 3].any()
    bad = sweep(small_obs)
    bad[4] = 3
    with pytest.raises(m2as.Error, match=r"step: action 3 of row 4 \(world 1, robot 1 of modality lidar\) is not "
                                         r"valid \(valid: 0, 1, 2, 4; 4 is NOP\)"):
        small.step(bad)
    small_twin = m2as.PerceivedEnv({"seed": 3, "world": {"objects": {"count": 3}}}, m2as.M2VAE(SPEC, seed=0),
                                   num_envs=2)
    small_twin.reset(seed=4)
    assert torch.equal(small.step(sweep(small_obs))[1], small_twin.step(sweep(small_obs))[1])
    bad = sweep(obs)
    bad[obs["active"].nonzero()[0]] = 9
    with pytest.raises(m2as.Error, match="step: action 9 of row .* is not valid .*4 is NOP"):
        env.step(bad)
    a = sweep(obs)
    obs["state"].zero_()  # the observations are the caller's copies: writing into them changes nothing in the worlds
    seen = []
    env.decide(lambda d: seen.append(float(d["state"].abs().sum())) or sweep(d))
    assert seen[0] > 0
    # Nothing moved: the same step as an environment that never saw the bad actions.
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = twin.step(a)
    assert torch.equal(r1, r2) and torch.equal(o1["state"], o2["state"])
    fresh = untrained_env(num_envs=1)
    with pytest.raises(m2as.Error, match="step: call reset"):
        fresh.step(torch.zeros(3, dtype=torch.long))


def test_bad_configs_and_files_raise_errors_that_name_them(tmp_path):
    with pytest.raises(m2as.Error, match="no_such_key"):
        m2as.PerceivedEnv({"env": {"no_such_key": 1}}, m2as.M2VAE(SPEC))
    missing = tmp_path / "missing.pt"
    with pytest.raises(m2as.Error, match="missing.pt"):
        m2as.PerceivedEnv(CONFIG, str(missing))
    with pytest.raises(m2as.Error, match="missing.pt"):
        m2as.PerceivedEnv.from_checkpoint(missing)
    with pytest.raises(m2as.Error, match="num_envs must be at least 1"):
        m2as.PerceivedEnv({}, m2as.M2VAE(SPEC), num_envs=0)
    with pytest.raises(m2as.Error, match="unknown option 'episodes'"):
        untrained_env().reset(options={"episodes": 3})
    with pytest.raises(m2as.Error, match="must be a seed, an integer >= 0"):
        untrained_env().reset(options={"first_episode": -1})
    with pytest.raises(m2as.Error, match="not both"):
        untrained_env().reset(seed=1, options={"first_episode": 5})
    with pytest.raises(m2as.Error, match="does not fit|modalit"):
        m2as.PerceivedEnv({}, m2as.M2VAE([("camera", 96), ("lidar", 64)]))


def rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def test_many_resets_do_not_grow_the_memory():
    env = untrained_env(num_envs=4)
    for s in range(20):  # warm up: allocator pools, the first worlds
        obs, _ = env.reset(seed=s)
        env.step(sweep(obs))
    before = rss_mb()
    for s in range(20, 420):
        obs, _ = env.reset(seed=s)
        env.step(sweep(obs))
    grown = rss_mb() - before
    assert grown < 10, f"RSS grew {grown:.1f} MB over 400 resets"


def test_separate_environments_step_on_threads_as_they_do_alone():
    def episode_returns(env, seed, out):
        obs, _ = env.reset(seed=seed)
        total = torch.zeros(env.num_envs, dtype=torch.float64)
        for _ in range(2 * env.max_steps):
            obs, reward, *_ = env.step(sweep(obs))
            total += reward
        out.append(total)

    vae = m2as.M2VAE(SPEC, seed=0)  # one M²VAE shared by every environment
    alone = []
    for seed in (1, 2):
        episode_returns(m2as.PerceivedEnv({}, vae, num_envs=4), seed, alone)
    envs = [m2as.PerceivedEnv({}, vae, num_envs=4) for _ in range(2)]
    results = [[], []]
    threads = [threading.Thread(target=episode_returns, args=(envs[i], i + 1, results[i])) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert torch.equal(results[0][0], alone[0]) and torch.equal(results[1][0], alone[1])


def test_decide_runs_a_python_policy_on_the_deciding_rows_and_checks_its_actions():
    env = untrained_env(num_envs=2)
    env.reset(seed=3)
    seen = []

    def first(d):
        seen.append(d["state"].shape[0])
        return sweep(d)

    joint = env.decide(first)
    assert joint.shape == (6,) and seen == [6]
    assert torch.equal(joint, sweep(env.reset(seed=3)[0]))
    with pytest.raises(m2as.Error, match="policy 'python': returned"):
        env.decide(lambda d: torch.zeros(2, dtype=torch.long))
    with pytest.raises(m2as.Error, match="policy 'python' raised"):
        env.decide(lambda d: 1 / 0)


def test_belief_gains_on_request_are_the_agents_expected_gains_of_each_candidate(vae):
    env = m2as.PerceivedEnv(CONFIG, vae, num_envs=3, belief_gains=True)
    obs, info = env.reset(seed=6)
    assert "belief_gain" not in untrained_env().reset(seed=6)[1]
    log_classes = math.log(len(env.world(0).classes))
    for _ in range(3):
        gain, padding = info["belief_gain"], info["candidate_object"] < 0
        assert gain.shape == (9, env.num_candidates)
        assert bool((gain[padding | ~obs["active"][:, None]] == -1).all())
        assert bool((gain[~padding & obs["active"][:, None]] >= 0).all())
        # The policies' own draws (draws 1), independent of the evaluator's (draws 0).
        assert torch.equal(gain, env.expected_gains("belief", draws=1))
        # A class-KL gain is the mutual information of class and observation: at most H(b_n) <= log C.
        assert float(gain.max()) <= log_classes + 1e-5
        obs, _, _, _, info = env.step(sweep(obs))


def test_the_gil_is_released_while_cpp_builds_the_worlds():
    """A Python thread keeps running during one long reset (32 worlds built in C++, about 0.3 s): with the GIL held it
    would get at most a switch interval of it (measured with a call that holds it: 2 % of its solo rate)."""
    env = untrained_env(num_envs=32)
    share, seconds = thread_share_during(lambda: env.reset(seed=1))
    assert seconds > 0.05 and share > 0.1, (share, seconds)
