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
    app_name: cskill-study
    template: |-
      cskill-study (python generalize.py): the generalization study. Every final network on the same paired
      test episodes far outside its training ranges, seed-level statistics of the paper's claim, maps,
      a behaviour analysis and reference controllers, into a report.

      Usage:
        cskill-study runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]' [out=DIR]
        cskill-study runs='runs/sweeps/DATE/*' grid_steps=3 episodes=1      (a quick look)
        cskill-study runs='runs/sweeps/DATE/*' include_unfinished=true     (runs that missed their rule, apart)
        cskill-study runs='runs/paper/*' ablations='{fair: "runs/fair/*"}'   (an ablation: groups ARCH@fair)

      Runs of any domain (fb, ll, llc, drive, cartpole, pendulum, or yours: +domain=path/to/NAME.yaml) and
      architecture (cs, c, s, s_large), and baseline runs of cskill-baseline, next to each other; one domain
      per study.

      The settings changed most:
        runs (no default): run directories or glob patterns
        out (default runs/study/DATE): where the report, stats.json and figures go
        grid_steps (default: the domain's): points per parameter axis of the test grid
        episodes (default: the domain's): episodes per grid point
        include_unfinished (default false): also study runs that missed their rule, as their own groups
        ablations (default null): runs of other protocols by name, {NAME: DIRS}
        references (default true): play the domain's reference controllers on the same episodes
        workers (default 0): evaluation processes (0: one per core)
        episode_cache (default runs/cache/episodes): networks' episodes kept once played (null: off)
        seed (default 12345): the test episodes' seed, the same for every network

      An interrupted study leaves out/INCOMPLETE and resumes from its episode cache. Every setting:
      docs/configuration.md; the resolved config: --cfg job.
