# Flappy Ball (docs/domains/flappy-ball.md): everything about the domain as data.
# The env supplies the observation size, the action space and the nominal values.
defaults:
  - /domain_schema@_here_
  - _self_

name: fb
env_id: cskill/FlappyBall-v0    # MultiBinary(2): two tanh outputs, each > 0 fires
env_kwargs:
  rules: authors                # the authors' game (FlappyBird_4D.py); "corrected": pipes at fixed track positions
action_labels: [flap, forward]
parameters:                     # training: +-20 %; generalization: +-75 %, 10 grid steps per axis
  flap:    {train: [-14.4, -9.6], general: [-21.0, -3.0], grid_steps: 10}
  fwd:     {train: [4.0, 6.0],    general: [1.25, 8.75],  grid_steps: 10}
  gravity: {train: [0.8, 1.2],    general: [0.25, 1.75],  grid_steps: 10}
  drag:    {train: [0.8, 1.2],    general: [0.25, 1.75],  grid_steps: 10}
objectives:                     # f0 safety, f1 performance
  - {name: hits,  source: "info:hits",  sense: min, hv_ref: 100.0}
  - {name: pipes, source: "info:pipes", sense: max, hv_ref: 0.0}
metrics:                        # hits = pipe_hits + 5 x offscreen_steps
  - {name: pipe_hits,       source: "info:pipe_hits"}
  - {name: offscreen_steps, source: "info:offscreen_steps"}
episodes_per_task: 5            # 4 tasks (one per parameter) x 5 = 20 episodes per generation
general_episodes: 3
stop:                           # the paper's rule: some individual with mean hits <= 0.01 and mean pipes >= 22
  - {objective: hits,  op: "<=", value: 0.01}
  - {objective: pipes, op: ">=", value: 22}
safety:
  - {objective: hits, op: "<=", value: 0.01}
selection: best_performance_among_safe
references:                     # played on the study's episodes: what is achievable, and a floor
  planner: "envs.flappy_ball.planner:planner_reference"      # knows the physics, plans ahead (an upper bound)
  heuristic: "envs.flappy_ball.planner:heuristic_reference"  # three fixed lines, no learning
behaviour:
  task: {flap: -7.0, gravity: 0.58, fwd: 8.75, drag: 0.58}
  position_key: position        # info["position"] = (distance along the course, screen y)
  obstacles_key: obstacles      # reset info["obstacles"] = pipe rectangles
  y_down: true
baseline:                       # gradient-RL baselines (baseline.py): a 2500-step task of -5 per off-screen step
  gamma: 0.99                   # needs short credit assignment: with RL Zoo's LunarLander values (0.999, 0.98,
  gae_lambda: 0.95              # entropy 0.01) PPO stayed uniform over 170k steps; with these it left the
  ent_coef: 0.0                 # screen's edges by 230k steps (hits 2540 -> 34 in the rule checks)
