"""``python generalize.py --help``: the command of :mod:`cskill.cli.study` (installed as ``cskill-study``)."""

from cskill.cli.study import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
