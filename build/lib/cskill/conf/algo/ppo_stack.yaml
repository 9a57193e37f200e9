# PPO with an MLP policy on the last 4 observations (frame stack): memory of a few steps only.
# Hyperparameters: RL Zoo's PPO for LunarLander-v2 (gamma 0.999, lambda 0.98, 4 epochs, entropy 0.01).
defaults:
  - /algo_schema@_here_
  - _self_

name: ppo_stack
kind: ppo
n_stack: 4
net_arch: [64, 64]
n_steps: 1024
batch_size: 64
n_epochs: 4
gamma: 0.999
gae_lambda: 0.98
ent_coef: 0.01
learning_rate: 3.0e-4
