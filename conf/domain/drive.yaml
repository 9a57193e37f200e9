# Driving (docs/domains/driving.md): the paper's CARLA domain rebuilt on highway-env (envs/driving/).
# The env supplies the observation size (5 rays), the action space (two tanh outputs) and the nominal values.
defaults:
  - /domain_schema@_here_
  - _self_

name: drive
env_id: cskill/Driving-v0       # Box(-1, 1, (2,)): steer = round(a0, 1), throttle = (a1 + 1) / 2
action_labels: [steer, throttle]
parameters:                     # training +-15 %; generalization +-35 %, a 35 x 35 grid
  alpha: {train: [0.85, 1.15], general: [0.65, 1.35], grid_steps: 35}
  beta:  {train: [0.85, 1.15], general: [0.65, 1.35], grid_steps: 35}
objectives:                     # both minimised; in training each the sum over the two tracks of a task
  - {name: path_cost,   source: "info:f0", sense: min, hv_ref: 20000.0}
  - {name: target_cost, source: "info:f1", sense: min, hv_ref: 6000.0}
metrics:                        # f0 = centre + penalty + steer_change
  - {name: centre,       source: "info:centre"}
  - {name: penalty,      source: "info:penalty"}
  - {name: steer_change, source: "info:steer_change"}
  - {name: reached,      source: "info:reached"}
tasks_per_parameter: 6          # 2 parameters x 6 values = 12 tasks per generation
episodes_per_task: 1
episode_variants:               # ... each driven on A and on A reversed, the two episodes' costs added
  track: [A, A_rev]
memory_reset: task              # the paper: memory carried from A to A_rev; the original code: episode
general_episodes: 1             # one episode per grid point (the physics is deterministic)
study_variants:                 # the study runs on the training track and on the unseen track B
  A: {track: A}
  B: {track: B}
stop:                           # the paper's rule on the two-track sums (the original code disabled it)
  - {objective: path_cost,   op: "<=", value: 2043.0}
  - {objective: target_cost, op: "<=", value: 55.0}
selection: nearest_origin       # the Pareto member nearest the origin, objectives scaled;
selection_weights: [1.0, 2.0]   # selection: weighted_squares is the original code's argmin f0^2 + 2 f1^2
evolution:
  population: 48                # mu 48 (the paper); NGEN was 900
behaviour:
  task: {alpha: 1.3, beta: 0.7}
  position_key: position        # info["position"] = (x, y) in CARLA's frame
  y_down: true
references:                     # played on the study's episodes (each variant's track)
  planner: "envs.driving.planner:planner_reference"         # knows the physics, plans ahead (an upper bound)
  heuristic: "envs.driving.reference:heuristic_reference"   # the fixed three-line rangefinder controller
reference_grid_steps: 18        # the references play every other point of the 35-step grid (the planner: ~0.5 s
                                # an episode; tools/planner_budget.py --domain drive)
feasible:                       # a world counts as feasible where the planner reaches the target (f1 <= 10 sqrt(10))
  - {objective: target_cost, op: "<=", value: 31.63}
