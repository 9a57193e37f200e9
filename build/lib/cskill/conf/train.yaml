# python train.py +domain=fb [arch=cs] [protocol=paper] [seed=0] [evolution.generations=...]
defaults:
  - train_schema
  - evaluator: auto
  - override hydra/job_logging: stdout
  - _self_

seed: 0
workers: 0          # evaluation processes (0 = one per core, 1 = in-process)

hydra:
  output_subdir: null   # train.py writes .hydra/ itself, once the run directory is its own (a refused run leaves it as it was)
  run:
    dir: runs/${oc.select:domain.name,nodomain}/${arch}/seed${seed}
  sweep:
    dir: runs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${oc.select:domain.name,nodomain}_${arch}_seed${seed}
  job:
    chdir: false
  help:
    app_name: train.py
    template: |-
      Evolve Context+Skill networks with NSGA-II (cskill).

      Usage:
        python train.py +domain=fb [arch=cs|c|s|s_large] [protocol=paper|fair] [seed=0] [key=value ...]
        python train.py -m +domain=fb arch=cs,c,s seed=0,1,2,3,4,5     (a seed sweep)
        python train.py +domain=fb hydra.run.dir=runs/mine             (run again to resume)

      Domains: the files of conf/domain (+domain=NAME). protocol=paper (default) evaluates only the
      offspring, as the paper; protocol=fair replays the parents on the same fresh episodes.
      tasks.sampling=per_episode (default, the paper) draws a fresh parameter value per episode;
      per_task one value per task. evaluator=auto|local|process|ray picks where rollouts run
      (evaluator=ray evaluator.address=auto joins a Ray cluster; unset: a local one).

      Outputs go to runs/DOMAIN/ARCH/seedN (sweeps: runs/sweeps/DATE/...); watch them with
        tensorboard --logdir runs
      Print the resolved config with --cfg job.

      == Settings and their defaults ==
      $CONFIG
