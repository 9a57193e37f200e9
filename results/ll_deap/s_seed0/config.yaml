domain:
  name: ll
  env_id: cskill/LunarLander-v0
  env_kwargs: {}
  action_labels:
  - noop
  - left
  - main
  - right
  parameters:
    main:
      train:
      - 18.0
      - 22.0
      general:
      - 10.0
      - 30.0
      grid_steps: 20
    side:
      train:
      - 0.9
      - 1.1
      general:
      - 0.5
      - 1.5
      grid_steps: 20
    mass:
      train:
      - 7.2
      - 8.8
      general:
      - 4.0
      - 12.0
      grid_steps: 20
  objectives:
  - name: reward
    source: return
    sense: max
    hv_ref: -500.0
  - name: landing_time
    source: length
    sense: min
    hv_ref: 1000.0
  metrics: []
  episodes_per_task: 5
  tasks_per_parameter: 1
  episode_variants: {}
  memory_reset: task
  general_episodes: 3
  study_variants: {}
  stop:
  - objective: reward
    op: '>='
    value: 200.0
  safety:
  - objective: reward
    op: '>='
    value: 200.0
  feasible: []
  selection: best_performance_among_safe
  selection_weights:
  - 1.0
  - 1.0
  references:
    planner: envs.lunar_lander.planner:planner_reference
    heuristic: envs.lunar_lander.reference:heuristic_reference
  reference_grid_steps: 5
  evolution: {}
  baseline: {}
  behaviour:
    task: {}
    position_key: null
    obstacles_key: null
    y_down: false
arch: s
protocol: paper
tasks:
  sampling: per_episode
evolution:
  population: 96
  generations: 2500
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
seed: 0
workers: 1
evaluator:
  kind: auto
  address: null
  num_actors: null
  cpus_per_actor: 1.0
  recycle_after: 500
stop_early: true
validation_episodes: 100
