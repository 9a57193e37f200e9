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
