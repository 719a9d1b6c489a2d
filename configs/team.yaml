# The recommended team (docs/active_sensing.md#team-test): the class-KL team of configs/class_kl.yaml with every
# object in view (I = N = 8 candidates), the class belief's entropy of each in the state, and the robots deciding in
# turn, each seeing which PoIs its teammates before it chose (docs/design.md#policy-state, #in-turn). The validation
# block chose these levers (experiments/team.yaml); on the test block, over 2 M²VAEs × 5 seeds, the team is more
# accurate than the I = 4 team with 1.1 fewer observations and above `lookahead` on accuracy, path and return
# (experiments/team_test.yaml). Every key not below is class_kl.yaml's.
base: class_kl.yaml

env:
  candidates: 8          # every object of the 8-object world in view (class_kl.yaml: the 4 nearest not yet observed)
  include_entropy: true  # each candidate's class-belief entropy H(b_n) / log C: what the team's observations left
  decide_in_turn: true   # robots decide in index order within a joint step, each state holding its teammates' claims
