# Curiosity against the perceived environment (docs/active_sensing.md#curiosity): the paper's closing hypothesis that a
# reward read from a trained VAE's statistics beats the intrinsic curiosity module (ICM, Pathak et al. 2017) for
# learning active sensing. Every arm is the recommended team (configs/team.yaml: every object in view, the class
# belief's entropy, deciding in turn, λ_d 0.7) with one change in what it learns from, the same 150 rounds of
# environment steps, and the same evaluation: the task's figures on the test block, paired with class_kl.
#   class_kl     the recommended team: the class belief's KL (expected)
#   latent_kl    the paper's reward: the M²VAE embedding's KL (expected); its return is in latent-KL units
#   icm_state    the ICM's reward on the policy state (the DQN's input) in place of the KL; the travel cost stays
#   icm_readings the ICM's reward on the raw reading a robot took last: no M²VAE in the reward
#   kl_icm       the KL plus the ICM's reward on the policy state
#   icm_end      the ICM on the policy state plus an extrinsic 0.25 per correctly classified PoI at the episode's end
#   end          the extrinsic end reward alone (and the travel cost): what icm_end's ICM adds to it
# η = 0.3 (the normalised ICM reward's standard deviation, about the class KL's per observation) and the end reward's
# 0.25 were set before any run; nothing was tuned on these episodes (docs/active_sensing.md#curiosity).
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/icm_vs_kl.yaml --out runs/icm
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [nearest, sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: class_kl
settings:
  class_kl: {config: configs/team.yaml}
  latent_kl: {config: configs/team.yaml, set: [env.reward_measure=latent_kl]}
  icm_state: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false]}
  icm_readings: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                  curiosity.input=readings]}
  kl_icm: {config: configs/team.yaml, set: [curiosity.icm=true]}
  icm_end: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                             curiosity.end_reward=0.25]}
  end: {config: configs/team.yaml, set: [curiosity.information=false, curiosity.end_reward=0.25]}
