# What the recommended team's reward and network choices add (docs/active_sensing.md#experiments,
# docs/design.md#reward): the class-KL reward paid as the chosen candidate's expected gain
# (configs/class_kl.yaml) against the realised class KL, the expected latent KL (the paper's
# measure), the team-mean reward instead of each robot's own, and the paper's concatenated
# network instead of the equivariant one; the rest as shipped (3-step returns, λ_d 0.7), 2 M²VAEs
# × 3 training seeds on the validation block, every setting paired with the reference on the
# same episodes (accuracy and path compare across rewards; team returns are each setting's own).
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/reward.yaml --out runs/reward
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3]
episodes: 200
split: validation
reference: recommended
settings:
  recommended: {config: configs/class_kl.yaml}
  realised: {config: configs/class_kl.yaml, set: [env.expected_reward=false]}
  latent_kl: {config: configs/class_kl.yaml, set: [env.reward_measure=latent_kl]}
  team_mean: {config: configs/class_kl.yaml, set: [env.team_reward=mean]}
  concat: {config: configs/class_kl.yaml, set: [agent.architecture=concat]}
