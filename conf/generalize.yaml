# python generalize.py runs=[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]   (or runs='runs/sweeps/X/*')
defaults:
  - study_schema
  - _self_

out: runs/study/${now:%Y-%m-%d_%H-%M-%S}
seed: 12345

hydra:
  run:
    dir: ${out}
  job:
    chdir: false
  help:
    app_name: generalize.py
    template: |-
      The generalization study of cskill: final networks on paired test episodes far outside
      their training ranges, paired statistics, maps and behaviour analysis.

      Usage:
        python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]' [out=DIR]
        python generalize.py runs='runs/sweeps/DATE/*' grid_steps=3 episodes=1   (a quick look)

      == Settings and their defaults ==
      $CONFIG
