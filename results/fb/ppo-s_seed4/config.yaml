domain:
  name: fb
  env_id: cskill/FlappyBall-v0
  env_kwargs:
    rules: authors
  action_labels:
  - flap
  - forward
  parameters:
    flap:
      train:
      - -14.4
      - -9.6
      general:
      - -21.0
      - -3.0
      grid_steps: 10
    fwd:
      train:
      - 4.0
      - 6.0
      general:
      - 1.25
      - 8.75
      grid_steps: 10
    gravity:
      train:
      - 0.8
      - 1.2
      general:
      - 0.25
      - 1.75
      grid_steps: 10
    drag:
      train:
      - 0.8
      - 1.2
      general:
      - 0.25
      - 1.75
      grid_steps: 10
  objectives:
  - name: hits
    source: info:hits
    sense: min
    hv_ref: 100.0
  - name: pipes
    source: info:pipes
    sense: max
    hv_ref: 0.0
  metrics:
  - name: pipe_hits
    source: info:pipe_hits
  - name: offscreen_steps
    source: info:offscreen_steps
  episodes_per_task: 5
  tasks_per_parameter: 1
  episode_variants: {}
  memory_reset: task
  general_episodes: 3
  study_variants: {}
  stop:
  - objective: hits
    op: <=
    value: 0.01
  - objective: pipes
    op: '>='
    value: 22.0
  safety:
  - objective: hits
    op: <=
    value: 0.01
  feasible: []
  selection: best_performance_among_safe
  selection_weights:
  - 1.0
  - 1.0
  references:
    planner: envs.flappy_ball.planner:planner_reference
    heuristic: envs.flappy_ball.planner:heuristic_reference
  reference_grid_steps: null
  evolution: {}
  baseline:
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.0
  behaviour:
    task:
      flap: -7.0
      gravity: 0.58
      fwd: 8.75
      drag: 0.58
    position_key: position
    obstacles_key: obstacles
    y_down: true
algo:
  name: ppo-s
  kind: ppo_arch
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
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  learning_rate: 0.0003
  clip_range: 0.2
  normalize_reward: true
arch: s
seed: 4
n_envs: 8
total_timesteps: 3000000
check_every: 50000
stop_early: true
checkpoint_every: 100000
validation_episodes: 100
progress: true
