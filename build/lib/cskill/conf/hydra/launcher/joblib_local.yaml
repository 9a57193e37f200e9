# python train.py -m hydra/launcher=joblib_local +domain=fb arch=cs,c,s seed=0,1,2
# One big machine: the sweep's runs side by side in joblib processes. Give each run
# workers=1 (and n_jobs about the core count) so that runs, not their evaluators, share the cores.
defaults:
  - joblib

n_jobs: 2
