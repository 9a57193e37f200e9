# python baseline.py +domain=fb [algo=recurrent_ppo|ppo_stack|rppo_arch [arch=cs|c|s]] [seed=0] [total_timesteps=...]
defaults:
  - baseline_schema
  - algo: recurrent_ppo
  - override hydra/job_logging: stdout
  - _self_

seed: 0
arch: null   # algo=rppo_arch (or ppo_arch): its actor's architecture (cs, c, s, s_large; default cs)

hydra:
  output_subdir: null
  run:
    dir: runs/${oc.select:domain.name,nodomain}/${algo.name}/seed${seed}
  sweep:
    dir: runs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${oc.select:domain.name,nodomain}_${algo.name}_seed${seed}
  job:
    chdir: false
  help:
    app_name: cskill-baseline
    template: |-
      cskill-baseline (python baseline.py): train a gradient-RL agent (stable-baselines3 / sb3-contrib) with
      domain randomization over the domain's training ranges, one parameter varied per task and a fresh value
      per episode, as evolution trains; its final agent enters a study next to evolved networks.

      Usage:
        cskill-baseline +domain=fb [algo=recurrent_ppo|ppo_stack|rppo_arch] [arch=cs|c|s] [seed=0]
        cskill-baseline -m +domain=ll algo=recurrent_ppo,ppo_stack seed=0,1,2      (a sweep)
        cskill-baseline -m +domain=fb algo=rppo_arch arch=cs,c,s seed=0,1,2,3,4     (evolution's networks, by PPO)
        cskill-baseline +domain=fb hydra.run.dir=runs/mine                       (run again to resume)

      Domains (+domain=NAME): fb, ll, llc, drive, cartpole, pendulum, or +domain=path/to/NAME.yaml.
      Algorithms (algo=): recurrent_ppo, an LSTM policy whose state lasts a task; ppo_stack, an MLP on the
      last 4 observations; rppo_arch, the evolved architecture's own Context/Skill/Controller as the actor
      (arch=cs, c or s; group rppo-ARCH), all three trained by the same RecurrentPPO with the same critic;
      ppo_arch, the earlier arm (cs and c by RecurrentPPO with a critic reading the actor's context, s by
      plain PPO), kept to read its runs.

      The settings changed most:
        algo (default recurrent_ppo): the agent and its algorithm
        arch (default null, cs for rppo_arch): the actor's architecture of an arch algo
        seed (default 0): every random draw of the run derives from it
        total_timesteps (default 3000000): env steps of training, the budget
        check_every (default 50000): env steps between checks of the domain's stopping rule
        stop_early (default true): stop once a check meets the stopping rule
        n_envs (default 8): envs stepped together, in one process
        algo.learning_rate (default: the algo's): Adam's step size
        algo.ent_coef (default: the algo's or the domain's): the entropy bonus
        validation_episodes (default 100): fresh episodes scoring the final agent (whole task sets)

      Outputs go to runs/DOMAIN/ALGO/seedN: final/agent.pt and final/summary.json, checkpoint/ (resume), tb/
      (tensorboard --logdir runs). A study reads them next to evolved runs:
        cskill-study runs='[runs/fb/cs/seed0,runs/fb/recurrent_ppo/seed0]'
      Every setting: docs/configuration.md; the resolved config: --cfg job.
