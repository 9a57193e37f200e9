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
    app_name: baseline.py
    template: |-
      Train a gradient-RL baseline (stable-baselines3 / sb3-contrib) with domain randomization over the
      domain's training ranges: one parameter varied per task, a fresh value per episode, as evolution.

      Usage:
        python baseline.py +domain=fb [algo=recurrent_ppo|ppo_stack|rppo_arch] [arch=cs|c|s] [seed=0]
        python baseline.py -m +domain=ll algo=recurrent_ppo,ppo_stack seed=0,1,2      (a sweep)
        python baseline.py -m +domain=fb algo=rppo_arch arch=cs,c,s seed=0,1,2,3,4      (evolution's networks, by PPO)
        python baseline.py +domain=fb hydra.run.dir=runs/mine                        (run again to resume)

      algo=recurrent_ppo: an LSTM policy whose state lasts a task (zeroed where the context module's is);
      algo=ppo_stack: an MLP on the last 4 observations;
      algo=rppo_arch arch=cs|c|s: the evolved architecture's own Context/Skill/Controller as the actor
      (study group rppo-cs, rppo-c, rppo-s), its memory zeroed where evolution zeroes it; all three trained
      by the same RecurrentPPO with the same critic (its own LSTM on the observation);
      algo=ppo_arch: the earlier arm (cs and c by RecurrentPPO with a critic reading the actor's context,
      s by plain PPO), kept to read its runs.
      Reward: the env's own (FB: pipes - hits per step;
      LL: Gymnasium's). Every check_every env steps the deterministic policy plays one fresh generation's
      tasks; when it meets the domain's stopping rule training stops (stop_early=false: it goes on).

      Outputs go to runs/DOMAIN/ALGO/seedN: final/agent.pt and final/summary.json (the study reads them
      next to evolved runs: python generalize.py runs='[runs/fb/cs/seed0,runs/fb/recurrent_ppo/seed0]' ...),
      checkpoint/ (resume), tb/ (tensorboard --logdir runs).

      == Settings and their defaults ==
      $CONFIG
