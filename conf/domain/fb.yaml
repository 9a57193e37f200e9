# Flappy Ball (shared/spec/flappy-ball.md): everything about the domain as data.
defaults:
  - schema
  - _self_

name: fb
env_id: cskill/FlappyBall-v0
obs_size: 6
n_actions: 2
action: threshold          # two tanh outputs, each > 0 fires: (flap, forward)
action_labels: [flap, forward]
parameters:                # training: +-20 %; generalization: +-75 %, 10 grid steps per axis
  flap:    {nominal: -12.0, train: [-14.4, -9.6], general: [-21.0, -3.0], grid_steps: 10}
  fwd:     {nominal: 5.0,   train: [4.0, 6.0],    general: [1.25, 8.75],  grid_steps: 10}
  gravity: {nominal: 1.0,   train: [0.8, 1.2],    general: [0.25, 1.75],  grid_steps: 10}
  drag:    {nominal: 1.0,   train: [0.8, 1.2],    general: [0.25, 1.75],  grid_steps: 10}
objectives:                # f0 safety, f1 performance
  - {name: hits,  source: "info:hits",  sense: min, hv_ref: 100.0}
  - {name: pipes, source: "info:pipes", sense: max, hv_ref: 0.0}
episodes_per_task: 5       # 4 tasks (one per parameter) x 5 = 20 episodes per generation
max_steps: 500
general_episodes: 3
stop:                      # the paper's rule: some individual with mean hits <= 0.01 and mean pipes >= 22
  - {objective: hits,  op: "<=", value: 0.01}
  - {objective: pipes, op: ">=", value: 22}
safety:
  - {objective: hits, op: "<=", value: 0.01}
selection: best_performance_among_safe
behaviour_task: {flap: -7.0, gravity: 0.58, fwd: 8.75, drag: 0.58}
