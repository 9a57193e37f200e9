"""Where the campaign stands: every planned run, done (in results/), started, queued or not yet queued.

    python tools/campaign/status.py --campaign DIR        # a table, then a count per folder (or CAMPAIGN=DIR)
    python tools/campaign/status.py --campaign DIR --remaining   # the planned runs not yet in results/ (a queue)

A run is *done* when its outputs are committed in ``results/FOLDER/ARCH_seedN/``; *finished* when its
run directory has ``final/summary.json`` but results/ does not have it yet (collect it:
``python tools/collect_results.py CAMPAIGN/FOLDER results/FOLDER``); *started* when its run directory
exists (an evolved run's generation is the number of per-generation tables it wrote, a baseline's env
steps those of its last checkpoint; "running" while it writes tables; "queued to resume" when it is not running
and a worker's running_N.txt or queue.txt names it;
while an evolved run is writing tables, its recent seconds per generation and the time left to its config's
last generation, from the tables' modification times); else *queued* or *not queued*.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import collect_results  # noqa: E402  (tools/: one reading of a run's config.yaml workers)

HERE = Path(__file__).resolve().parent
PLAN = HERE / "plan.txt"
RESULTS = ROOT / "results"  # the committed runs (tests point it elsewhere)


def plan_file(name: str | None) -> Path:
    """``plan.txt``, or ``plan_NAME.txt``: a campaign of its own, with its own code (``code_commit_NAME.txt``)."""
    return PLAN if not name else HERE / f"plan_{name}.txt"


def plan(path: Path | None = None) -> list[str]:
    path = PLAN if path is None else path
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]


def _name(algo: str, overrides: list[str]) -> str:
    """A baseline's name in results/ and in its sweep: the algo's, or ``PREFIX-ARCH`` for an algo whose actor is
    an architecture (``rppo-cs`` for ``rppo_arch arch=cs``, ``ppo-cs`` for ``ppo_arch``)."""
    from cskill.config import ARCH_ALGOS

    prefix = ARCH_ALGOS.get(algo)
    if prefix is None:
        return algo
    arch = next((o.split("=", 1)[1] for o in overrides if o.startswith("arch=")), "cs")
    return f"{prefix}-{arch}"


def where(line: str, campaign: Path) -> tuple[Path, Path]:
    """(run directory in the campaign, its folder in results/) of a plan line: "FOLDER ARCH SEED [OVERRIDE ...]"
    or "baseline FOLDER ALGO SEED"; the domain is FOLDER up to its first "_" (a run directory is named by its
    domain, as Hydra's sweep names it)."""
    words = line.split()
    if words[0] == "baseline":
        folder, name, seed = words[1:4]
        name = _name(name, words[4:])
        sweep = campaign / f"baseline_{folder}"
    else:
        folder, name, seed = words[:3]
        sweep = campaign / folder
    domain = folder.split("_")[0]
    return sweep / f"{domain}_{name}_seed{seed}", RESULTS / folder / f"{name}_seed{seed}"


def pace_s(run: Path, tables: list[Path], window: int = 50, idle_s: float = 900.0) -> tuple[float, int] | None:
    """(seconds per generation, the config's last generation) from the last ``window`` tables' times (the
    median gap), or None when the run has not written a table for ``idle_s`` seconds (it is not running) or
    its target cannot be read."""
    target = _target(run)
    if len(tables) < 2 or target is None:
        return None
    times = sorted(t.stat().st_mtime for t in tables)[-window:]
    if time.time() - times[-1] > idle_s or times[-1] <= times[0]:
        return None
    gaps = sorted(b - a for a, b in zip(times, times[1:]))
    return gaps[len(gaps) // 2], target  # the median: a pause (a session's end) inside the window does not count


def _target(run: Path) -> int | None:
    """The last generation of an evolved run's config (None without one)."""
    if not (run / "config.yaml").exists():
        return None
    target = (yaml.safe_load((run / "config.yaml").read_text()).get("evolution") or {}).get("generations")
    return int(target) if target else None


def processes(run: Path) -> int:
    """The evaluation processes a run (a run directory or its results/ folder) uses: its config.yaml's
    ``workers`` as collect_results reads it, with 0 (one per core) as this machine's cores."""
    return collect_results.workers(run) or (os.cpu_count() or 1)


def _hm(seconds: float) -> str:
    hours, minutes = divmod(round(seconds / 60), 60)
    return f"{f'{hours} h ' if hours else ''}{minutes} min"


def pace(run: Path, tables: list[Path]) -> str:
    """ ", S s/generation, ~T to generation G" while the run is writing tables, else ""."""
    got = pace_s(run, tables)
    if got is None:
        return ""
    per_gen, target = got
    return f", {per_gen:.1f} s/generation, ~{_hm(max(target - len(tables), 0) * per_gen)} to generation {target}"


def time_left(line: str, campaign: Path) -> float | None:
    """Core-seconds a run not yet done still needs (wall time x its evaluation processes, so a ``workers=2``
    run's hour counts as two): from its pace while it runs, else the median core time of the committed runs
    of its domain and architecture (of its domain if none); None without either."""
    run, result = where(line, campaign)
    tables = list((run / "tables").glob("gen_*.npz")) if run.exists() else []
    got = pace_s(run, tables)
    if got is not None:
        return max(got[1] - len(tables), 0) * got[0] * processes(run)
    baseline = line.split()[0] == "baseline"
    walls = []
    for pattern in (f"{result.name.rsplit('_seed', 1)[0]}_seed*", *([] if baseline else ["*_seed*"])):
        summaries = [(json.loads(f.read_text()), f.parent) for f in result.parent.glob(f"{pattern}/summary.json")]
        walls = sorted(
            s["wall_time_s"] * processes(d)
            for s, d in summaries  # an evolved run's kind: evolved only
            if s.get("wall_time_s") and (baseline or "generations" in s)
        )
        if walls:
            break
    if not walls:
        return None
    target = _target(run)
    done = len(tables) / target if tables and target else 0.0  # a stopped evolved run's share
    return walls[len(walls) // 2] * max(1.0 - done, 0.0)


def state(line: str, campaign: Path, queued: set[str]) -> tuple[str, str]:
    run, result = where(line, campaign)
    if (result / "summary.json").exists():
        s = json.loads((result / "summary.json").read_text())
        rule = f"rule met at {s['rule_met_at']}" if s.get("rule_met") else "rule not met"
        return "done", f"{rule}, {s.get('wall_time_s', 0) / 60:.0f} min"
    if (run / "final" / "summary.json").exists():
        return "finished", f"not yet in results/: python tools/collect_results.py {run.parent} {result.parent}"
    if run.exists():
        ckpt = run / "checkpoint" / "state.json"
        if ckpt.exists():
            return "started", f"{json.loads(ckpt.read_text())['timesteps']:,} env steps ({run})"
        tables = list((run / "tables").glob("gen_*.npz"))
        going = pace(run, tables)  # non-empty while the run writes tables
        return ("running" if going else "started"), (
            f"generation {len(tables)} ({run}){going}{', queued to resume' if line in queued and not going else ''}"
        )
    return ("queued", "") if line in queued else ("not queued", "")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--campaign", type=Path, default=os.environ.get("CAMPAIGN"), help="the campaign directory (default: $CAMPAIGN)"
    )
    ap.add_argument("--remaining", action="store_true", help="print the plan lines not in results/, in order")
    ap.add_argument(
        "--plan",
        default=os.environ.get("CAMPAIGN_PLAN", ""),
        help="another campaign's plan: plan_NAME.txt (default: plan.txt, or $CAMPAIGN_PLAN)",
    )
    ap.add_argument(
        "--cores",
        type=int,
        default=os.cpu_count() or 1,
        help="cores sharing the runs left, for the time estimate (default: this machine's)",
    )
    args = ap.parse_args(argv)
    if args.campaign is None:
        ap.error("give the campaign directory: --campaign DIR, or CAMPAIGN=DIR in the environment")
    args.campaign = Path(args.campaign)
    queued = set()
    for f in [args.campaign / "queue.txt", *sorted(args.campaign.glob("running_*.txt"))]:  # a worker's own line
        queued |= set(f.read_text().splitlines()) if f.exists() else set()
    rows = [(line, *state(line, args.campaign, queued)) for line in plan(plan_file(args.plan))]
    if args.remaining:
        for line in (line for line, st, _ in rows if st != "done"):  # nothing at all once every run is done
            print(line)
        return
    width = max(len(line) for line, _, _ in rows)
    for line, st, detail in rows:
        print(f"{line:<{width}}  {st:<10}  {detail}".rstrip())
    counts: dict[str, dict[str, int]] = {}
    for line, st, _ in rows:
        key = " ".join(line.split()[:2]) if line.startswith("baseline") else line.split()[0]  # e.g. "drive_long"
        counts.setdefault(key, {}).setdefault(st, 0)
        counts[key][st] += 1
    print()
    for key, c in counts.items():
        print(f"{key}: " + ", ".join(f"{n} {st}" for st, n in sorted(c.items())))
    left = [(line, time_left(line, args.campaign)) for line, st, _ in rows if st not in ("done", "finished")]
    known = [t for _, t in left if t is not None]
    if left:
        unknown = [line for line, t in left if t is None]
        print(
            f"\nleft: about {_hm(sum(known))} of core time (wall time x evaluation processes) for {len(known)} "
            f"runs (a running run from its pace, the others from the median core time of their committed kind), "
            f"about {_hm(sum(known) / args.cores)} of wall time on {args.cores} cores"
            + (f"; {len(unknown)} without an estimate ({unknown[0]}, ...)" if unknown else "")
        )


if __name__ == "__main__":
    main()
