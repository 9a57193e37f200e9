# LunarLander with continuous actions: ll with Gymnasium's Box(2) (main throttle, lateral engine).
defaults:
  - ll
  - _self_

name: llc
env_id: cskill/LunarLanderContinuous-v0   # the two tanh outputs are the continuous action
action_labels: [main, lateral]
references:
  heuristic: "envs.lunar_lander.reference:heuristic_reference_continuous"
