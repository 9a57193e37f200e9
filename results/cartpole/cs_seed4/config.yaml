domain:
  name: cartpole
  env_id: cskill/CartPole-v0
  env_kwargs: {}
  action_labels:
  - push_left
  - push_right
  parameters:
    gravity:
      train:
      - 7.84
      - 11.76
      general:
      - 2.45
      - 17.15
      grid_steps: 5
      bounds: null
      attribute: null
    masscart:
      train:
      - 0.8
      - 1.2
      general:
      - 0.25
      - 1.75
      grid_steps: 5
      bounds: null
      attribute: null
    masspole:
      train:
      - 0.08
      - 0.12
      general:
      - 0.025
      - 0.175
      grid_steps: 5
      bounds: null
      attribute: null
    pole_length:
      train:
      - 0.4
      - 0.6
      general:
      - 0.125
      - 0.875
      grid_steps: 5
      bounds: null
      attribute: null
    force_mag:
      train:
      - 8.0
      - 12.0
      general:
      - 2.5
      - 17.5
      grid_steps: 5
      bounds: null
      attribute: null
  objectives:
  - name: abs_x
    source: info:abs_x
    sense: min
    hv_ref: 2.4
  - name: balanced
    source: length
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
  - objective: balanced
    op: '>='
    value: 495.0
  - objective: abs_x
    op: <=
    value: 0.05
  safety:
  - objective: abs_x
    op: <=
    value: 0.05
  feasible: []
  selection: best_performance_among_safe
  selection_weights:
  - 1.0
  - 1.0
  references: {}
  reference_grid_steps: null
  evolution: {}
  baseline:
    gamma: 0.98
    gae_lambda: 0.8
    ent_coef: 0.0
  behaviour:
    task: {}
    position_key: null
    obstacles_key: null
    y_down: false
arch: cs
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
