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
algo:
  name: ppo_stack
  kind: ppo
  arch: ''
  n_stack: 4
  net_arch:
  - 64
  - 64
  lstm_hidden_size: 32
  enable_critic_lstm: false
  n_steps: 1024
  batch_size: 64
  n_epochs: 4
  gamma: 0.9
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 0.001
  clip_range: 0.2
  normalize_reward: true
arch: null
seed: 2
n_envs: 8
total_timesteps: 1000000
check_every: 50000
stop_early: true
checkpoint_every: 100000
validation_episodes: 100
progress: true
