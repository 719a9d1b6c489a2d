#!/usr/bin/python3
"""Paired differences of a learnt team against a baseline evaluated in another folder on the same episodes
(docs/active_sensing.md#team-test): `m2as compare` pairs policies of one folder, this pairs run r's team
(TEAM_r/evaluation_episodes.csv, policy dqn) with POLICY in BASE_r, matched by episode seed, pooled over the runs
with the two-stage bootstrap of docs/design.md#metrics (runs with replacement, then episodes; 10 000 resamples, seed 0).

  /usr/bin/python3 scripts/paired_across.py --policy lookahead \
      --team runs/team_test/i8_turn/vae-0/seed-1/eval,... --base runs/team_test/i4/vae-0/baselines,...

--policy dqn pairs two learnt teams; --return-scale multiplies the team's returns first (1/3 puts a team trained on the
team's sum, VDN, in the mean's units: docs/active_sensing.md#credit).
"""
import argparse
import csv

import numpy as np

KEYS = ['accuracy', 'path_length', 'observations', 'team_return']


def rows(folder, policy):
    with open(f'{folder}/evaluation_episodes.csv') as f:
        return {int(r['seed']): r for r in csv.DictReader(f) if r['policy'] == policy}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--team', required=True, help='evaluation folders of the team, comma-separated, one per run')
    p.add_argument('--base', required=True, help='evaluation folders holding the baseline, one per run, same order')
    p.add_argument('--policy', required=True, help='the baseline policy in the --base folders')
    p.add_argument('--return-scale', type=float, default=1.0, help="factor on the team's returns (default 1)")
    a = p.parse_args()
    teams, bases = a.team.split(','), a.base.split(',')
    if len(teams) != len(bases):
        raise SystemExit(f'paired_across: {len(teams)} team folders for {len(bases)} baseline folders')
    runs = []
    for t, b in zip(teams, bases):
        team, base = rows(t, 'dqn'), rows(b, a.policy)
        common = sorted(set(team) & set(base))
        if not common:
            raise SystemExit(f'paired_across: {t} and {b} share no episode')
        scale = {k: a.return_scale if k == 'team_return' else 1.0 for k in KEYS}
        runs.append(np.array([[scale[k] * float(team[e][k]) - float(base[e][k]) for k in KEYS] for e in common]))
    rng = np.random.default_rng(0)
    point = np.concatenate(runs).mean(0)
    boot = []
    for _ in range(10000):
        pick = rng.integers(0, len(runs), len(runs))
        boot.append(np.concatenate([runs[i][rng.integers(0, len(runs[i]), len(runs[i]))] for i in pick]).mean(0))
    lo, hi = np.percentile(np.array(boot), [2.5, 97.5], axis=0)
    print(f'dqn − {a.policy} ({len(runs)} runs): ' +
          ', '.join(f'{k} {point[i]:+.3f} [{lo[i]:+.3f}, {hi[i]:+.3f}]' for i, k in enumerate(KEYS)))


if __name__ == '__main__':
    main()
