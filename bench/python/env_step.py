#!/usr/bin/python3
"""The perceived environment's joint step through the Python module, side by side with the C++ BM_PerceivedEnvJointStep
(bench/bench_perceived_env.cpp): the binding's overhead (docs/benchmarks.md#python).

The same program on both sides: the default world (PerceivedEnvOptions() defaults: an empty config), an M²VAE of the
spec sizes with random weights from seed 0, one thread, freed memory kept in the process; every robot drives to its
nearest open PoI (action 0 where valid, NOP otherwise), and a world whose robots have nothing left to observe is reset
outside the timed region. Items = joint steps × worlds, as the C++ benchmark counts them. Python's timed region holds
the action computation (torch ops from Python), env.step and the dicts it returns.

The overhead is measured in one process: the module's own C++ loop (`_native_joint_steps`, the benchmark's loop on the
same environment) and the Python loop play the same episodes alternately, so the machine's drift between runs does
not enter the ratio; BM_PerceivedEnvJointStep's own figure is printed beside it.

    PYTHONPATH=build/python /usr/bin/python3 bench/python/env_step.py [--cpp build/bin/m2as_bench] [--steps 600]
"""
import argparse
import json
import subprocess
import time

import torch

import m2as

SPEC = [("camera", 96), ("lidar", 64), ("proximity", 64)]


def nearest_actions(obs, num_candidates):
    can = obs["mask"][:, 0] & obs["active"]
    actions = torch.where(can, 0, num_candidates)
    return actions, bool(can.all())


def python_seconds(env, steps, first):
    """`steps` timed joint steps through the module from episode `first` on; the timed seconds."""
    I, E = env.num_candidates, env.num_envs
    obs, _ = env.reset(options={"first_episode": first})
    n, timed = 0, 0.0
    while n < steps:
        t0 = time.perf_counter()
        actions, all_can = nearest_actions(obs, I)
        if not all_can:  # as the C++ benchmark: reset outside the timed region
            first += E
            obs, _ = env.reset(options={"first_episode": first})
            continue
        obs, *_ = env.step(actions)
        timed += time.perf_counter() - t0
        n += 1
    return timed


def in_process(worlds, steps, repeats):
    """The same environment and episodes stepped alternately by the C++ loop and through the module: the best rate of
    each (items = steps × worlds per second)."""
    env = m2as.PerceivedEnv({}, m2as.M2VAE(SPEC, seed=0), num_envs=worlds, autoreset=False)
    native, python = [], []
    for _ in range(repeats):
        seconds, _ = env._native_joint_steps(steps, 1)
        native.append(steps * worlds / seconds)
        python.append(steps * worlds / python_seconds(env, steps, 1))
    return max(native), max(python)


def cpp_steps_per_second(binary, repetitions):
    out = subprocess.run([binary, "--benchmark_filter=BM_PerceivedEnvJointStep", "--benchmark_format=json",
                          f"--benchmark_repetitions={repetitions}"], capture_output=True, text=True, check=True)
    best = {}
    for b in json.loads(out.stdout)["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        worlds = int(b["name"].split("/")[1])
        best[worlds] = max(best.get(worlds, 0.0), b["items_per_second"])
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cpp", default="build/bin/m2as_bench", help="the C++ benchmark binary ('' to skip it)")
    p.add_argument("--steps", type=int, default=600, help="timed joint steps per repeat and side")
    p.add_argument("--repeats", type=int, default=5, help="alternations (the best of each side is reported)")
    args = p.parse_args()
    torch.set_num_threads(1)
    m2as.keep_freed_memory()
    rows = {w: in_process(w, args.steps if w > 1 else 4 * args.steps, args.repeats) for w in (1, 16)}
    cpp = cpp_steps_per_second(args.cpp, 3) if args.cpp else {}
    print(f"joint steps × worlds per second, 1 thread (torch {torch.__version__}, m2as {m2as.__version__}); best of "
          f"{args.repeats} alternations of the same episodes; BM_PerceivedEnvJointStep best of 3")
    print("| worlds | through the module | C++ loop, same process | module / C++ loop | BM_PerceivedEnvJointStep |")
    print("|---|---|---|---|---|")
    for w in (1, 16):
        native, python = rows[w]
        c = cpp.get(w)
        print(f"| {w} | {python:,.0f} | {native:,.0f} | {python / native:.3f} | {f'{c:,.0f}' if c else '–'} |")


if __name__ == "__main__":
    main()
