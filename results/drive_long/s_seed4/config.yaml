domain:
  name: drive
  env_id: cskill/Driving-v0
  env_kwargs: {}
  action_labels:
  - steer
  - throttle
  parameters:
    alpha:
      train:
      - 0.85
      - 1.15
      general:
      - 0.65
      - 1.35
      grid_steps: 35
    beta:
      train:
      - 0.85
      - 1.15
      general:
      - 0.65
      - 1.35
      grid_steps: 35
  objectives:
  - name: path_cost
    source: info:f0
    sense: min
    hv_ref: 20000.0
  - name: target_cost
    source: info:f1
    sense: min
    hv_ref: 6000.0
  metrics:
  - name: centre
    source: info:centre
  - name: penalty
    source: info:penalty
  - name: steer_change
    source: info:steer_change
  - name: reached
    source: info:reached
  episodes_per_task: 1
  tasks_per_parameter: 6
  episode_variants:
    track:
    - A
    - A_rev
  memory_reset: task
  general_episodes: 1
  study_variants:
    A:
      track: A
    B:
      track: B
  stop:
  - objective: path_cost
    op: <=
    value: 2043.0
  - objective: target_cost
    op: <=
    value: 55.0
  safety: []
  feasible:
  - objective: target_cost
    op: <=
    value: 31.63
  selection: nearest_origin
  selection_weights:
  - 1.0
  - 2.0
  references:
    planner: envs.driving.planner:planner_reference
    heuristic: envs.driving.reference:heuristic_reference
  reference_grid_steps: 18
  evolution:
    population: 48
  baseline: {}
  behaviour:
    task:
      alpha: 1.3
      beta: 0.7
    position_key: position
    obstacles_key: null
    y_down: true
arch: s
protocol: paper
tasks:
  sampling: per_episode
evolution:
  population: 48
  generations: 500
  crossover_prob: 0.9
  crossover_eta: 20.0
  crossover_prob_var: 0.5
  mutation_eta: 20.0
  gene_bound: 5.0
  init_std: 1.0
log:
  checkpoint_every: 5
  pareto_image_every: 25
  tables_every: 1
  progress: true
  print_every: 10
seed: 4
workers: 1
evaluator:
  kind: auto
  address: null
  num_actors: null
  cpus_per_actor: 1.0
  recycle_after: 500
stop_early: false
validation_episodes: 100
