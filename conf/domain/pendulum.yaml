# Pendulum (docs/domains/pendulum.md): Gymnasium's Pendulum-v1 with CARL's context features set per episode.
# The env supplies the observation size, the action space and the nominal values (CARL's defaults).
defaults:
  - /domain_schema@_here_
  - _self_

name: pendulum
env_id: cskill/Pendulum-v0      # Box(1) in [-2, 2]: one tanh output, mapped onto the torque's range
action_labels: [torque]
parameters:                     # training: +-20 %; generalization: +-75 %, all three at once, 10 grid steps per axis
  g: {train: [8.0, 12.0], general: [2.5, 17.5],  grid_steps: 10}
  m: {train: [0.8, 1.2],  general: [0.25, 1.75], grid_steps: 10}
  l: {train: [0.8, 1.2],  general: [0.25, 1.75], grid_steps: 10}
objectives:                     # f0 safety: mean squared torque; f1 performance: share of steps upright (0.2 rad)
  - {name: torque_sq, source: "info:torque_sq", sense: min, hv_ref: 4.0}
  - {name: upright,   source: "info:upright",   sense: max, hv_ref: 0.0}
episodes_per_task: 10           # 3 tasks (one per parameter) x 10 = 30 episodes per generation (10 start states)
general_episodes: 3
stop:                           # some individual swings up and holds the pole on most of the training episodes
  - {objective: upright,   op: ">=", value: 0.7}
  - {objective: torque_sq, op: "<=", value: 1.0}
safety:
  - {objective: torque_sq, op: "<=", value: 1.0}
selection: best_performance_among_safe
baseline:                       # gradient-RL baselines (baseline.py): RL Zoo's PPO settings for Pendulum-v1
  gamma: 0.9
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 1.0e-3
