# The ICM's reward scale η chosen on the validation block (docs/active_sensing.md#curiosity), before the test block's
# comparison (experiments/icm_vs_kl.yaml): the ICM on the policy state in place of the KL (icm_state) with η 0.1, 0.3
# (the value set before any run) and 1.0, each on 2 M²VAEs × 2 seeds, at the shipped λ_d 0.7. The rule, written
# before the runs: the η of the highest mean team return (class-KL units, the task's value of information less
# travel) is the comparison's η for every ICM arm; the episodes are the validation block's, never the test block's.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/icm_eta.yaml --out runs/icm_eta
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2]
episodes: 200
split: validation
baselines: [nearest, tour]
reference: eta0_3
settings:
  eta0_1: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false, curiosity.eta=0.1]}
  eta0_3: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false]}
  eta1_0: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false, curiosity.eta=1.0]}
