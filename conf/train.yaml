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
    app_name: cskill-train
    template: |-
      cskill-train (python train.py): evolve Context+Skill networks with two-objective NSGA-II on a domain
      whose physics change from episode to episode, as the paper does. Resumable; logs to TensorBoard.

      Usage:
        cskill-train +domain=fb [arch=cs] [seed=0] [key=value ...]
        cskill-train -m +domain=fb arch=cs,c,s seed=0,1,2,3,4             (a seed sweep)
        cskill-train +domain=fb hydra.run.dir=runs/mine                    (run again to resume)

      Domains (+domain=NAME): fb (Flappy Ball), ll (LunarLander), llc (LunarLander, continuous), drive
      (driving), cartpole, pendulum; or a domain file of your own, +domain=path/to/NAME.yaml
      (docs/your-own-domain.md). Architectures (arch=): cs (Context+Skill), c (Context only), s (Skill only), s_large
      (Skill only, about as many parameters as cs).

      The settings changed most:
        arch (default cs): the network's architecture
        seed (default 0): every random draw of the run derives from it
        protocol (default paper): paper plays only the offspring; fair replays the parents too
        evolution.population (default 96): individuals per generation (a domain may set its own)
        evolution.generations (default 2500): the limit; the domain's stopping rule usually ends a run sooner
        stop_early (default true): end the run when the domain's stopping rule is met
        tasks.sampling (default per_episode): a fresh parameter value per episode, or per_task
        workers (default 0): evaluation processes (0: one per core, 1: in this process)
        validation_episodes (default 100): fresh episodes scoring the final network (whole task sets)
        hydra.run.dir (default runs/DOMAIN/ARCH/seedN): where the run writes; the same one resumes it

      Outputs: config.yaml, checkpoint.npz, tables/, tb/ (tensorboard --logdir runs), final/network.pt and
      final/summary.json. Every setting, with its meaning: docs/configuration.md; the resolved config of a
      command line: --cfg job.
