# LunarLander (docs/domains/lunar-lander.md) on Gymnasium's LunarLander-v3 physics.
# Paper units: main 20 = Gymnasium's 13.0, side 1 = 0.6, mass 8 = hull density 5.0 (see envs/lunar_lander/).
# The env supplies the observation size, the action space and the nominal values.
defaults:
  - /domain_schema@_here_
  - _self_

name: ll
env_id: cskill/LunarLander-v0   # Discrete(4): four tanh outputs, the largest picks the action
action_labels: [noop, left, main, right]
parameters:                     # training +-10 %; generalization +-50 %, 20 grid steps per axis
  main: {train: [18.0, 22.0], general: [10.0, 30.0], grid_steps: 20}
  side: {train: [0.9, 1.1],   general: [0.5, 1.5],   grid_steps: 20}
  mass: {train: [7.2, 8.8],   general: [4.0, 12.0],  grid_steps: 20}
objectives:                     # f0 safety: total episode reward (max); f1 performance: landing time (min)
  - {name: reward,       source: return, sense: max, hv_ref: -500.0}
  - {name: landing_time, source: length, sense: min, hv_ref: 1000.0}
episodes_per_task: 5            # 3 tasks x 5 = 15 episodes per individual per generation
general_episodes: 3
stop:                           # the paper's rule: some individual with mean reward >= 200
  - {objective: reward, op: ">=", value: 200.0}
safety:                         # final network: the fastest lander among those with mean reward >= 200
  - {objective: reward, op: ">=", value: 200.0}
selection: best_performance_among_safe
references:                     # played on the study's episodes (the planner replays its copies: a sub-grid)
  planner: "envs.lunar_lander.planner:planner_reference"          # knows the physics, plans ahead (an upper bound)
  heuristic: "envs.lunar_lander.reference:heuristic_reference"    # Gymnasium's own fixed heuristic lander
reference_grid_steps: 5         # the references play the 5 x 5 x 5 points of the 20-step grid's
