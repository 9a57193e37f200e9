# python generalize.py runs=[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]   (or runs='runs/sweeps/X/*')
defaults:
  - study_schema
  - evaluator: auto
  - override hydra/job_logging: stdout
  - _self_

out: runs/study/${now:%Y-%m-%d_%H-%M-%S}
seed: 12345

hydra:
  output_subdir: null   # nothing is written before the study has checked its inputs
  run:
    dir: .
  job:
    chdir: false
  help:
    app_name: generalize.py
    template: |-
      The generalization study of cskill: final networks on paired test episodes far outside
      their training ranges, seed-level statistics, maps and behaviour analysis.

      Usage:
        python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]' [out=DIR]
        python generalize.py runs='runs/sweeps/DATE/*' grid_steps=3 episodes=1   (a quick look)
        python generalize.py runs='runs/sweeps/DATE/*' include_unfinished=true  (runs that missed their rule, apart)
        python generalize.py runs='runs/paper/*' ablations='{fair: "runs/fair/*"}'   (an ablation: groups ARCH@fair)

      Only runs whose stopping rule was met are studied unless include_unfinished=true (a gradient-RL
      baseline run of baseline.py, and a run with its rule off, stop_early=false, count as finished at
      the end of their budget). Runs of baseline.py
      enter next to evolved ones: runs='[runs/fb/cs/seed0,runs/fb/recurrent_ppo/seed0]'.
      Runs trained under another protocol (an ablation) enter by name through ablations={NAME: DIRS}: their
      groups are ARCH@NAME, with the claim read among them and each tested against the paper's ARCH.
      The domain's reference controllers (a planner that knows the physics, a fixed heuristic) play the
      same episodes (references=false skips them); their results are cached in reference_cache.
      Each network's episodes are kept in episode_cache once played (null: off), so an interrupted
      study, or one with a run added, plays only what it has not played with the same code.
      An interrupted study leaves out/INCOMPLETE; a finished one has no such file.

      == Settings and their defaults ==
      $CONFIG
