# sb3-contrib RecurrentPPO: an LSTM policy whose state lasts a whole task (zeroed where the context
# module's is). A 32-unit LSTM without a critic LSTM (about 6x faster than the default 256 units).
defaults:
  - /algo_schema@_here_
  - _self_

name: recurrent_ppo
kind: recurrent_ppo
n_stack: 1
net_arch: [64, 64]
lstm_hidden_size: 32
enable_critic_lstm: false
n_steps: 512
batch_size: 128
n_epochs: 4
gamma: 0.999
gae_lambda: 0.98
ent_coef: 0.01
learning_rate: 3.0e-4
