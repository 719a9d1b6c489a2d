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
#   kl_icm_readings  the KL plus the ICM on raw readings: an ICM on readings that sees a classifying team's
#                observations, for the probe of what its features hold (icm_readings' team stops at once)
#   icm_features class_kl's team with the state's μ replaced by the φ of kl_icm_readings' ICM of the same M²VAE and
#                seed, frozen (docs/design.md#icm-state): the ICM's embedding as the policy's input
#   class_kl_no_entropy, icm_features_no_entropy  the same two without the class belief's entropies in the state, so
#                that μ or φ alone tells the team what its observations have resolved
# The fronts (docs/design.md#fronts): class_kl, icm_state, kl_icm and icm_end again at λ_d 0.4 and 1.0 (settings
# *_l0_4, *_l1_0), each arm's three teams of one M²VAE and seed scored by the area under their accuracy-path front
# between clairvoyant's and tour's paths, with stop (the prior alone) as the floor. latent_kl, icm_readings and end
# are at λ_d 0.7 only (latent_kl is 1.6 × as slow; the other two stop at once).
# η = 0.3 (the normalised ICM reward's standard deviation, about the class KL's per observation) and the end reward's
# 0.25 were set before any run; nothing was tuned on these episodes (docs/active_sensing.md#curiosity).
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/icm_vs_kl.yaml --out runs/icm
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [nearest, stop, sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: class_kl
settings:
  class_kl: {config: configs/team.yaml}
  class_kl_l0_4: {config: configs/team.yaml, set: [env.travel_cost=0.4]}
  class_kl_l1_0: {config: configs/team.yaml, set: [env.travel_cost=1.0]}
  latent_kl: {config: configs/team.yaml, set: [env.reward_measure=latent_kl]}
  icm_state: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false]}
  icm_state_l0_4: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                    env.travel_cost=0.4]}
  icm_state_l1_0: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                    env.travel_cost=1.0]}
  icm_readings: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                  curiosity.input=readings]}
  kl_icm: {config: configs/team.yaml, set: [curiosity.icm=true]}
  kl_icm_l0_4: {config: configs/team.yaml, set: [curiosity.icm=true, env.travel_cost=0.4]}
  kl_icm_l1_0: {config: configs/team.yaml, set: [curiosity.icm=true, env.travel_cost=1.0]}
  kl_icm_readings: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.input=readings]}
  icm_features: {config: configs/team.yaml, state_icm_from: kl_icm_readings}
  class_kl_no_entropy: {config: configs/team.yaml, set: [env.include_entropy=false]}
  icm_features_no_entropy: {config: configs/team.yaml, set: [env.include_entropy=false],
                            state_icm_from: kl_icm_readings}
  icm_end: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                             curiosity.end_reward=0.25]}
  icm_end_l0_4: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                  curiosity.end_reward=0.25, env.travel_cost=0.4]}
  icm_end_l1_0: {config: configs/team.yaml, set: [curiosity.icm=true, curiosity.information=false,
                                                  curiosity.end_reward=0.25, env.travel_cost=1.0]}
  end: {config: configs/team.yaml, set: [curiosity.information=false, curiosity.end_reward=0.25]}
fronts:
  class_kl: [class_kl_l0_4, class_kl, class_kl_l1_0]
  icm_state: [icm_state_l0_4, icm_state, icm_state_l1_0]
  kl_icm: [kl_icm_l0_4, kl_icm, kl_icm_l1_0]
  icm_end: [icm_end_l0_4, icm_end, icm_end_l1_0]
