domain:
  name: pendulum
  env_id: cskill/Pendulum-v0
  env_kwargs: {}
  action_labels:
  - torque
  parameters:
    g:
      train:
      - 8.0
      - 12.0
      general:
      - 2.5
      - 17.5
      grid_steps: 10
      bounds: null
      attribute: null
    m:
      train:
      - 0.8
      - 1.2
      general:
      - 0.25
      - 1.75
      grid_steps: 10
      bounds: null
      attribute: null
    l:
      train:
      - 0.8
      - 1.2
      general:
      - 0.25
      - 1.75
      grid_steps: 10
      bounds: null
      attribute: null
  objectives:
  - name: torque_sq
    source: info:torque_sq
    sense: min
    hv_ref: 4.0
  - name: upright
    source: info:upright
    sense: max
    hv_ref: 0.0
  metrics: []
  episodes_per_task: 10
  tasks_per_parameter: 1
  episode_variants: {}
  memory_reset: task
  general_episodes: 3
  study_variants: {}
  stop:
  - objective: upright
    op: '>='
    value: 0.7
  - objective: torque_sq
    op: <=
    value: 1.0
  safety:
  - objective: torque_sq
    op: <=
    value: 1.0
  feasible: []
  selection: best_performance_among_safe
  selection_weights:
  - 1.0
  - 1.0
  references: {}
  reference_grid_steps: null
  evolution: {}
  baseline:
    gamma: 0.9
    gae_lambda: 0.95
    ent_coef: 0.0
    learning_rate: 0.001
  behaviour:
    task: {}
    position_key: null
    obstacles_key: null
    y_down: false
arch: c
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
seed: 4
workers: 1
evaluator:
  kind: auto
  address: null
  num_actors: null
  cpus_per_actor: 1.0
  recycle_after: 500
stop_early: true
validation_episodes: 100
