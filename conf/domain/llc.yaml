# LunarLander, continuous actions (shared/spec/lunar-lander.md) on Gymnasium's LunarLander-v3 physics.
# Paper units: main 20 = Gymnasium's 13.0, side 1 = 0.6, mass 8 = hull density 5.0 (see envs/lunar_lander.py).
defaults:
  - schema
  - _self_

name: llc
env_id: cskill/LunarLanderContinuous-v0   # Box(2): main throttle, lateral engine
obs_size: 8
n_actions: 2
action: tanh                    # the two tanh outputs are the continuous action
action_labels: [main, lateral]
parameters:                     # training +-10 %; generalization +-50 %, 20 grid steps per axis
  main: {nominal: 20.0, train: [18.0, 22.0], general: [10.0, 30.0], grid_steps: 20}
  side: {nominal: 1.0,  train: [0.9, 1.1],   general: [0.5, 1.5],   grid_steps: 20}
  mass: {nominal: 8.0,  train: [7.2, 8.8],   general: [4.0, 12.0],  grid_steps: 20}
objectives:                     # f0 safety: total episode reward (max); f1 performance: landing time (min)
  - {name: reward,       source: return, sense: max, hv_ref: -500.0}
  - {name: landing_time, source: length, sense: min, hv_ref: 1000.0}
episodes_per_task: 5            # 3 tasks x 5 = 15 episodes per individual per generation
max_steps: 1000
general_episodes: 3
stop:                           # the paper's rule: some individual with mean reward >= 200
  - {objective: reward, op: ">=", value: 200.0}
safety:                         # final network: the fastest lander among those with mean reward >= 200
  - {objective: reward, op: ">=", value: 200.0}
selection: best_performance_among_safe
