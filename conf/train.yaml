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
  help:
    app_name: train.py
    template: |-
      Evolve Context+Skill networks with NSGA-II (cskill).

      Usage:
        python train.py +domain=fb [arch=cs|c|s|s_large] [seed=0] [key=value ...]
        python train.py -m +domain=fb arch=cs,c,s seed=0,1,2,3,4,5     (a seed sweep)
        python train.py +domain=fb hydra.run.dir=runs/mine             (run again to resume)

      Outputs go to runs/DOMAIN/ARCH/seedN (sweeps: runs/sweeps/DATE/...); watch them with
        tensorboard --logdir runs
      Print the resolved config with --cfg job.

      == Config groups ==
      $APP_CONFIG_GROUPS
      == Settings and their defaults ==
      $CONFIG
