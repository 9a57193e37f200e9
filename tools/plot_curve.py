"""Learning curves from runs' final/curve.csv (or results/DOMAIN/ARCH_seedN/curve.csv) as one PNG.

    python tools/plot_curve.py results/drive/cs_seed0 --out docs/drive_cs_curve.png

One panel per objective: each run's best and median score of the population per
generation (the scores the protocol keeps), with the stopping rule's threshold.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import yaml  # noqa: E402


def _curve(run: Path) -> tuple[dict[str, list[float]], dict]:
    """A run's curve columns and config; a missing or malformed one ends the program with a message."""
    path = run / "final" / "curve.csv" if (run / "final" / "curve.csv").exists() else run / "curve.csv"
    if not path.exists():
        raise SystemExit(
            f"error: {run} has no curve ({run / 'final' / 'curve.csv'} or {run / 'curve.csv'}): is it "
            "a finished run or a results entry?"
        )
    try:
        with path.open() as f:
            rows = list(csv.DictReader(f))
        if not rows:
            raise ValueError("it has no rows")
        cols = {k: [float(r[k]) for r in rows] for k in rows[0]}
        if "generation" not in cols:
            raise ValueError("it has no 'generation' column")
        cfg = _config(yaml.safe_load((run / "config.yaml").read_text()))
    except (OSError, ValueError, TypeError, KeyError, yaml.YAMLError, csv.Error, RecursionError) as err:
        raise SystemExit(
            f"error: {path} (or its config.yaml) is not a readable learning curve ({type(err).__name__}: {err})"
        ) from None
    return cols, cfg


def _config(cfg) -> dict:
    """The parts of a run's config.yaml the plot reads, type-checked (a received file is data): ``arch``, ``seed``,
    ``domain.name``, ``domain.objectives`` (each with a ``name``) and ``domain.stop`` (each a mapping with an
    ``objective``, an ``op`` and a numeric ``value``)."""
    if not isinstance(cfg, dict) or not isinstance(cfg.get("domain"), dict):
        raise ValueError("its config.yaml has no domain mapping")
    d = cfg["domain"]
    if (
        not isinstance(cfg.get("arch"), str)
        or not isinstance(cfg.get("seed"), int)
        or not isinstance(d.get("name"), str)
    ):
        raise ValueError("its config.yaml needs arch, seed and domain.name")
    objectives = d.get("objectives")
    if not isinstance(objectives, list) or not all(
        isinstance(o, dict) and isinstance(o.get("name"), str) for o in objectives
    ):
        raise ValueError("its domain.objectives is not a list of objectives with names")
    for rule in d.get("stop") or []:
        ok = isinstance(rule, dict) and isinstance(rule.get("objective"), str) and isinstance(rule.get("op"), str)
        if not ok or not isinstance(rule.get("value"), (int, float)) or isinstance(rule.get("value"), bool):
            raise ValueError(f"its domain.stop entry {str(rule)[:60]} is not objective/op/value")
    return cfg


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="run directories or results entries")
    ap.add_argument("--out", default="curve.png")
    ap.add_argument("--log", action="store_true", help="logarithmic score axes")
    args = ap.parse_args(argv)
    first = _curve(Path(args.runs[0]))[1]["domain"]
    objectives = [o["name"] for o in first["objectives"]]
    fig, axes = plt.subplots(1, len(objectives), figsize=(5.5 * len(objectives), 3.6), dpi=90, squeeze=False)
    for run in map(Path, args.runs):
        cols, cfg = _curve(run)
        label = f"{cfg['arch']} seed {cfg['seed']}"
        missing = [c for name in objectives for c in (f"train_{name}_best", f"train_{name}_median") if c not in cols]
        if missing:
            raise SystemExit(f"error: {run}'s curve has no column {missing[0]!r} (another domain's run?)")
        for ax, name in zip(axes[0], objectives):
            (line,) = ax.plot(cols["generation"], cols[f"train_{name}_best"], label=f"{label} best")
            ax.plot(
                cols["generation"],
                cols[f"train_{name}_median"],
                color=line.get_color(),
                alpha=0.4,
                linestyle="--",
                label=f"{label} median",
            )
    for ax, name in zip(axes[0], objectives):
        for rule in first.get("stop", []):
            if rule["objective"] == name:
                ax.axhline(
                    rule["value"], color="k", linewidth=0.8, linestyle=":", label=f"rule {rule['op']} {rule['value']:g}"
                )
        ax.set_xlabel("generation")
        ax.set_ylabel(name)
        if args.log:
            ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle(f"{first['name']}: population scores per generation")
    fig.tight_layout()
    try:
        fig.savefig(args.out)
    except (OSError, ValueError) as err:
        raise SystemExit(f"error: cannot write {args.out} ({err}); choose a writable .png path") from None
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
