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
algo:
  name: rppo-s
  kind: rppo_arch
  arch: s
  n_stack: 1
  net_arch:
  - 64
  - 64
  lstm_hidden_size: 32
  enable_critic_lstm: false
  n_steps: 512
  batch_size: 128
  n_epochs: 4
  gamma: 0.999
  gae_lambda: 0.98
  ent_coef: 0.01
  learning_rate: 0.001
  clip_range: 0.2
  normalize_reward: true
arch: s
seed: 3
n_envs: 8
total_timesteps: 3000000
check_every: 50000
stop_early: true
checkpoint_every: 100000
validation_episodes: 100
progress: true
