# CartPole (docs/domains/cartpole.md): Gymnasium's CartPole-v1 with CARL's context features set per episode.
# The env supplies the observation size, the action space and the nominal values (CARL's defaults).
defaults:
  - /domain_schema@_here_
  - _self_

name: cartpole
env_id: cskill/CartPole-v0      # Discrete(2): two tanh outputs, the larger one pushes
action_labels: [push_left, push_right]
parameters:                     # training: +-20 %; generalization: +-75 %, all five at once, 5 grid steps per axis
  gravity:   {train: [7.84, 11.76], general: [2.45, 17.15],  grid_steps: 5}
  masscart:  {train: [0.8, 1.2],    general: [0.25, 1.75],   grid_steps: 5}
  masspole:  {train: [0.08, 0.12],  general: [0.025, 0.175], grid_steps: 5}
  pole_length: {train: [0.4, 0.6],  general: [0.125, 0.875], grid_steps: 5}   # half the pole (CARL's length)
  force_mag: {train: [8.0, 12.0],   general: [2.5, 17.5],    grid_steps: 5}
objectives:                     # f0 safety: the cart's mean distance from the track's centre; f1 performance
  - {name: abs_x,    source: "info:abs_x", sense: min, hv_ref: 2.4}
  - {name: balanced, source: length,       sense: max, hv_ref: 0.0}
episodes_per_task: 10           # 5 tasks (one per parameter) x 10 = 50 episodes per generation (10 start states)
general_episodes: 3
stop:                           # some individual balances (nearly) every training episode, near the centre
  - {objective: balanced, op: ">=", value: 495.0}
  - {objective: abs_x,    op: "<=", value: 0.05}
safety:
  - {objective: abs_x, op: "<=", value: 0.05}
selection: best_performance_among_safe
baseline:                       # gradient-RL baselines (baseline.py): RL Zoo's PPO discount and lambda for CartPole-v1
  gamma: 0.98
  gae_lambda: 0.8
  ent_coef: 0.0
