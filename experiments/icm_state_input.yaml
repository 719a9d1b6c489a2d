# The ICM's features as the policy's input without the class belief's entropies (docs/active_sensing.md#curiosity-part3):
# experiments/icm_vs_kl.yaml's kl_icm_readings, class_kl_no_entropy and icm_features_no_entropy (the same settings, so
# the same runs), paired with class_kl_no_entropy instead of class_kl. Run icm_vs_kl.yaml first (or this file trains
# them), then
#   m2as experiment --config experiments/icm_state_input.yaml --out runs/icm --report-only
# (the report replaces runs/icm/summary.md; icm_vs_kl.yaml's --report-only writes its own back).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [nearest, stop, sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: class_kl_no_entropy
settings:
  kl_icm_readings: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.input=readings]}
  class_kl_no_entropy: {config: configs/team.yaml, set: [env.include_entropy=false]}
  icm_features_no_entropy: {config: configs/team.yaml, set: [env.include_entropy=false],
                            state_icm_from: kl_icm_readings}
