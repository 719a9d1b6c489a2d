#!/usr/bin/python3
"""How often robots observe one PoI in the same joint step (docs/active_sensing.md#credit), from render-episode's
episode.csv files: the steps with observations, those in which two or more robots observed one PoI, and the
observations on such PoIs.

  for s in $(seq 2000000000 2000000029); do
    build/bin/m2as render-episode --checkpoint runs/default/rl-team/checkpoint.pt --seed $s --out runs/episodes/$s --no-video
  done
  /usr/bin/python3 scripts/shared_pois.py runs/episodes/*/episode.csv
"""
import collections
import csv
import sys


def main():
    files = sys.argv[1:]
    if not files:
        raise SystemExit(__doc__)
    steps = shared_steps = observations = shared_observations = 0
    for path in files:
        with open(path) as f:
            by_step = collections.defaultdict(list)
            for r in csv.DictReader(f):
                if r['action'] == 'observe':
                    by_step[r['step']].append(r['object'])
        for objects in by_step.values():
            steps += 1
            observations += len(objects)
            on_shared = sum(n for n in collections.Counter(objects).values() if n > 1)
            shared_steps += on_shared > 0
            shared_observations += on_shared
    print(f'{len(files)} episodes: {shared_steps} of {steps} steps with observations had two or more robots on one PoI '
          f'({100 * shared_steps / max(steps, 1):.0f} %); {shared_observations} of {observations} observations were on '
          f'such PoIs ({100 * shared_observations / max(observations, 1):.0f} %)')


if __name__ == '__main__':
    main()
