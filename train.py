"""Evolve Context+Skill networks: ``python train.py +domain=fb [arch=cs] [seed=0]``.

Examples:
    python train.py +domain=fb
    python train.py +domain=fb arch=s seed=3 evolution.generations=50 evolution.population=48
    python train.py -m +domain=fb arch=cs,c,s seed=0,1,2,3,4,5      # a seed sweep
Run again with the same ``hydra.run.dir=...`` to resume from its checkpoint.
"""

from cskill.cli.train import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
