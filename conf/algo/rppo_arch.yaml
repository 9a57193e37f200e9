# This package's Context, Skill and Controller (the evolved network of architecture `arch`) as the actor,
# every architecture trained by one algorithm, sb3-contrib's RecurrentPPO, with one critic: its own LSTM of 10
# on the observation, then net_arch, the same for cs, c and s (it never sees the actor's context). S's actor is
# memoryless inside the recurrent machinery. Its study group is rppo-ARCH. See cskill/baseline/arch_policy.py.
defaults:
  - /algo_schema@_here_
  - _self_

name: rppo-${.arch}
kind: rppo_arch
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
