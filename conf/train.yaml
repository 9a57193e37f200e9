# python train.py +domain=fb [arch=cs] [seed=0] [evolution.generations=...]
defaults:
  - train_schema
  - arch: cs
  - _self_

seed: 0
workers: 0          # evaluation processes (0 = one per core, 1 = in-process)

hydra:
  run:
    dir: runs/${oc.select:domain.name,nodomain}/${arch.name}/seed${seed}
  sweep:
    dir: runs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${oc.select:domain.name,nodomain}_${arch.name}_seed${seed}
  job:
    chdir: false
