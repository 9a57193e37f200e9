"""``python baseline.py --help``: the command of :mod:`cskill.cli.baseline` (installed as ``cskill-baseline``)."""

from cskill.cli.baseline import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
