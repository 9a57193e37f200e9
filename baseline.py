"""Train a gradient-RL baseline: ``python baseline.py +domain=fb [algo=recurrent_ppo|ppo_stack] [seed=0]``.

Examples:
    python baseline.py +domain=fb algo=recurrent_ppo seed=0
    python baseline.py +domain=ll algo=ppo_stack total_timesteps=2000000
    python baseline.py -m +domain=fb algo=recurrent_ppo,ppo_stack seed=0,1,2     # a sweep
Run again with the same ``hydra.run.dir=...`` to resume from its checkpoint. The study takes the run
directories next to evolved ones: ``python generalize.py runs='[runs/fb/cs/seed0,runs/fb/recurrent_ppo/seed0]'``.
"""

from cskill.cli.baseline import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
