# This package's Context, Skill and Controller (the evolved network of architecture `arch`) as the actor,
# trained by PPO (RecurrentPPO when the architecture has a context module). Its study group is ppo-ARCH.
# The action distribution stands on the controller's tanh outputs (see cskill/baseline/arch_policy.py);
# net_arch is the critic's. The rest: the recurrent_ppo baseline's settings.
defaults:
  - /algo_schema@_here_
  - _self_

name: ppo-${.arch}
kind: ppo_arch
arch: ${cskill.default:${arch},cs}   # from the command line's arch= (cs, c, s, s_large)
n_stack: 1
net_arch: [64, 64]
n_steps: 512
batch_size: 128
n_epochs: 4
gamma: 0.999
gae_lambda: 0.98
ent_coef: 0.01
learning_rate: 3.0e-4
