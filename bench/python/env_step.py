#!/usr/bin/python3
"""The perceived environment's joint step through the Python module, side by side with the C++ BM_PerceivedEnvJointStep
(bench/bench_perceived_env.cpp): the binding's overhead (docs/benchmarks.md#python).

The same program on both sides: the default world (PerceivedEnvOptions() defaults: an empty config), an M²VAE of the
spec sizes with random weights from seed 0, one thread, freed memory kept in the process; every robot drives to its
nearest open PoI (action 0 where valid, NOP otherwise), and a world whose robots have nothing left to observe is reset
outside the timed region. Items = joint steps × worlds, as the C++ benchmark counts them. Python's timed region holds
the action computation (torch ops from Python), env.step and the dicts it returns.

    PYTHONPATH=build/python /usr/bin/python3 bench/python/env_step.py [--cpp build/bin/m2as_bench] [--seconds 5]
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


def python_steps_per_second(worlds, seconds, repeats):
    env = m2as.PerceivedEnv({}, m2as.M2VAE(SPEC, seed=0), num_envs=worlds, autoreset=False)
    I = env.num_candidates
    next_first = 1
    best = 0.0
    obs, _ = env.reset(options={"first_episode": next_first})
    for _ in range(repeats):
        steps, timed = 0, 0.0
        while timed < seconds:
            t0 = time.perf_counter()
            actions, all_can = nearest_actions(obs, I)
            if not all_can:  # as the C++ benchmark: reset outside the timed region
                next_first += worlds
                obs, _ = env.reset(options={"first_episode": next_first})
                continue
            obs, *_ = env.step(actions)
            timed += time.perf_counter() - t0
            steps += 1
        best = max(best, steps * worlds / timed)
    return best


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
    p.add_argument("--seconds", type=float, default=3.0, help="timed seconds per repeat")
    p.add_argument("--repeats", type=int, default=3, help="repeats (the best is reported, as for the C++ side)")
    args = p.parse_args()
    torch.set_num_threads(1)
    m2as.keep_freed_memory()
    py = {w: python_steps_per_second(w, args.seconds, args.repeats) for w in (1, 16)}
    cpp = cpp_steps_per_second(args.cpp, args.repeats) if args.cpp else {}
    print(f"joint steps × worlds per second, 1 thread (torch {torch.__version__}, m2as {m2as.__version__}); "
          f"best of {args.repeats}")
    print("| worlds | Python (m2as.PerceivedEnv) | C++ (BM_PerceivedEnvJointStep) | Python / C++ |")
    print("|---|---|---|---|")
    for w in (1, 16):
        c = cpp.get(w)
        print(f"| {w} | {py[w]:,.0f} | {f'{c:,.0f}' if c else '–'} | {f'{py[w] / c:.3f}' if c else '–'} |")


if __name__ == "__main__":
    main()
