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
  gamma: 0.98
  gae_lambda: 0.8
  ent_coef: 0.0
  learning_rate: 0.0003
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
