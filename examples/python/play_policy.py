#!/usr/bin/python3
"""Plays a trained run's exported policy.pt (TorchScript, `m2as export policy`) through m2as.PerceivedEnv and checks it
decides as the C++ evaluation does (docs/python.md#policy-pt).

Two ways, on the same episodes:
  1. m2as.evaluate with the TorchScript policy as a Python policy beside `dqn` (the checkpoint's network in C++):
     every episode's outcome must be the same, so every paired difference is 0;
  2. a plain Gymnasium-style loop over env.reset / env.decide / env.step: every episode's path and observations must
     equal `dqn`'s rows of that evaluation's evaluation_episodes.csv, and its return to 1e-4 (relative). The
     evaluation plays E = 20 worlds at a time and lets the spare worlds of a last, partial batch idle; the loop's
     spare worlds play, so their robots join the batched fusion, and M²VAE sums over batches of other sizes differ
     in the last bits (seen: 4e-6 of a return).
Exits 1 when either differs.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/play_policy.py --run runs/default/rl-team
"""
import argparse
import csv
import os
import sys

import torch

import m2as


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--run", required=True, help="a run folder of m2as train (checkpoint.pt and policy.pt)")
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--out", default=None, help="the evaluation's folder (default RUN/python_policy)")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = args.out or os.path.join(args.run, "python_policy")
    checkpoint = os.path.join(args.run, "checkpoint.pt")
    policy = torch.jit.load(os.path.join(args.run, "policy.pt"))
    print(f"play_policy.py: {os.path.join(args.run, 'policy.pt')}: heads {list(policy.modality_names())}, "
          f"state {policy.state_dim()}, actions {policy.num_actions()}")

    def act(d):  # what the robots see, nothing else: state, modality (head) and the valid actions
        with torch.no_grad():
            return policy.act(d["state"], d["head"], d["mask"])

    # 1. The evaluation with both beside each other.
    result = m2as.evaluate(act, name="policy_pt", checkpoint=checkpoint, policies=["dqn"], episodes=args.episodes,
                           out=out, reference="dqn")
    diffs = result["paired"]["policies"]["policy_pt"]
    unequal = {metric: d["mean"] for metric, d in diffs.items() if d["mean"] != 0 or d["ci95"] != [0, 0]}
    rows = [r for r in csv.DictReader(open(os.path.join(out, "evaluation_episodes.csv")))]
    dqn = {int(r["seed"]): r for r in rows if r["policy"] == "dqn"}
    mine = {int(r["seed"]): r for r in rows if r["policy"] == "policy_pt"}
    keys = ("team_return", "path_length", "observations", "accuracy")
    unequal_rows = [s for s in dqn if any(dqn[s][k] != mine[s][k] for k in keys)]

    # 2. The same episodes in a loop of one's own.
    env = m2as.PerceivedEnv.from_checkpoint(checkpoint, num_envs=min(args.episodes, 20), autoreset=False)
    first = result["split"]["first_seed"]
    loop_unequal, played = [], 0
    for start in range(0, args.episodes, env.num_envs):
        obs, info = env.reset(options={"first_episode": first + start})
        done = torch.zeros(env.num_envs, dtype=torch.bool)
        while not done.all():
            obs, reward, terminated, truncated, info = env.step(env.decide(act))
            for e in info["final"].nonzero().flatten().tolist():
                seed = int(info["seed"][e])
                if seed not in dqn:
                    continue  # beyond the episodes asked for
                played += 1
                got = (float(info["episode_return"][e]), float(info["path_length"][e]), int(info["observations"][e]))
                want = (float(dqn[seed]["team_return"]), float(dqn[seed]["path_length"]),
                        int(float(dqn[seed]["observations"])))
                if abs(got[0] - want[0]) > 1e-4 * max(1.0, abs(want[0])) or got[1] != want[1] or got[2] != want[2]:
                    loop_unequal.append((seed, got, want))
            done |= terminated | truncated

    print(result["table"])
    print(f"play_policy.py: the evaluation: policy.pt and dqn differ on {len(unequal_rows)} of {len(dqn)} episodes"
          f" (paired differences not 0: {unequal or 'none'})")
    print(f"play_policy.py: the loop: {played} episodes, {len(loop_unequal)} differ from dqn's rows")
    for seed, got, want in loop_unequal[:5]:
        print(f"  seed {seed}: loop {got}, evaluation {want}")
    if unequal or unequal_rows or loop_unequal or played != len(dqn):
        sys.exit(1)


if __name__ == "__main__":
    main()
