"""The generalization study: ``python generalize.py runs=[DIR,...]`` (glob patterns allowed).

Examples:
    python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]'
    python generalize.py runs='runs/sweeps/2026-12-14_10-00-00/*' out=runs/study/fb
    python generalize.py runs='[...]' grid_steps=3 episodes=1   # a quick look
Writes to ``out``: episodes.npz (the per-episode table), report.md, PNG figures,
stats.json, GIFs of the behaviour task, and TensorBoard images under tb/. Until it
has finished, ``out`` holds a file INCOMPLETE. A domain with study variants (driving:
tracks A and B) gets one such study per variant in ``out/NAME/`` and an index
``out/report.md``.
"""

from cskill.cli.study import entry, main  # noqa: F401  (main: the Hydra app)

if __name__ == "__main__":
    entry()
