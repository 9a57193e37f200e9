"""``python train.py --help``: the command of :mod:`cskill.cli.train` (installed as ``cskill-train``)."""

from cskill.cli.train import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
