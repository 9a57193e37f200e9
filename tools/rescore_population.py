"""How lucky were a run's survivors? Its final population replayed on fresh training-range episodes.

Under the paper's protocol (pymoo's NSGA-II evaluates only offspring) an individual keeps the scores of the
episodes it was born on for as long as it survives, so the best recorded scores of a late population can be
luck that does not repeat. This replays every individual of a finished run's ``final/population.npz`` on the
run's validation episodes (the same fresh episodes as ``final/summary.json``'s validation, so the final
network's row reproduces its validation scores, a check that is printed) and sets the recorded scores beside
the fresh ones.

    python tools/rescore_population.py "$CAMPAIGN/ll/ll_cs_seed0" [RUN ...] [--json OUT] [--workers N]
    python tools/rescore_population.py results/fb/*_seed* --json results/fb/rescored.json   (committed runs)
    python tools/rescore_population.py results/ll/cs_seed3 --merge --json results/ll/rescored.json \
        --md results/ll/rescored.md      (one new run added to a committed table; the others are not replayed)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cskill.config import Sampling  # noqa: E402
from cskill.domain import Domain  # noqa: E402
from cskill.evaluation import Genomes, make_evaluator  # noqa: E402
from cskill.run import validation_tasks  # noqa: E402
from cskill.study.runs import load_networks  # noqa: E402
from cskill.trust import trusted_domain  # noqa: E402


def final_row(X: np.ndarray, recorded: np.ndarray, genome: np.ndarray, final_scores: list[float]) -> tuple[int, int]:
    """(the final network's row in the population, how many rows hold its genome).

    Offspring are evaluated once, on the episodes they are born on, so a clone of a parent (a child that
    crossover and mutation left unchanged) is the same genome with another recorded score. Among the copies,
    the final network is the one whose recorded scores the trainer chose (``summary.json``'s ``final``)."""
    rows = np.flatnonzero((X == genome[None]).all(axis=1))
    if not len(rows):
        raise ValueError("the final network's genome is not in the final population")
    exact = [r for r in rows if np.allclose(recorded[r], final_scores, rtol=0, atol=1e-6)]
    if not exact:
        raise ValueError(
            f"no copy of the final network in the final population has its recorded scores "
            f"{list(final_scores)} (copies: {recorded[rows].tolist()}): do summary.json and "
            f"final/population.npz come from the same run?"
        )
    return int(exact[0]), len(rows)


def rescore(run: Path, workers: int = 1) -> dict:
    """Recorded and fresh scores of every individual of the run's final population, and their summary."""
    final = next((f for f in (run / "final", run) if (f / "population.npz").exists()), None)  # a run, or results/
    if final is None:
        raise FileNotFoundError(f"{run / 'final' / 'population.npz'} not found: is {run} a finished evolved run?")
    net = load_networks([run], include_unfinished=True)[0]
    summary, cfg = net.summary, yaml.safe_load((run / "config.yaml").read_text())
    domain = Domain(trusted_domain(net.domain, source=str(run)))  # the installed domain, the run's env kwargs
    pop = np.load(final / "population.npz")
    X, recorded = pop["X"], pop["scores"]
    tasks = validation_tasks(domain, net.seed, int(cfg.get("validation_episodes", 100)), Sampling(summary.sampling))
    evaluator = make_evaluator(domain, workers)
    try:
        fresh = domain.scores(evaluator.evaluate(Genomes(net.arch, X), tasks), len(X))
    finally:
        evaluator.close()
    row, copies = final_row(X, recorded, net.genome, [summary.final[ob.name] for ob in domain.objectives])
    where = run.resolve()
    where = where.relative_to(ROOT) if where.is_relative_to(ROOT) else where  # results/... in a checkout
    out = {
        "run": str(where),
        "arch": net.arch,
        "seed": net.seed,
        "episodes": int(tasks.n_episodes),
        "population": len(X),
        "final_row": row,
        "final_copies": copies,
        "distinct_genomes": len(np.unique(X, axis=0)),
        "objectives": {},
    }
    for j, ob in enumerate(domain.objectives):
        sign = 1 if ob.sense.value == "max" else -1
        best_rec = int(np.argmax(sign * recorded[:, j]))
        best_fresh = int(np.argmax(sign * fresh[:, j]))
        rho = stats.spearmanr(recorded[:, j], fresh[:, j]).statistic
        out["objectives"][ob.name] = {
            "sense": ob.sense.value,
            "recorded_median": float(np.median(recorded[:, j])),
            "fresh_median": float(np.median(fresh[:, j])),
            "best_recorded": {"recorded": float(recorded[best_rec, j]), "fresh": float(fresh[best_rec, j])},
            "best_fresh": {"recorded": float(recorded[best_fresh, j]), "fresh": float(fresh[best_fresh, j])},
            "spearman": float(rho),
            "final": {
                "recorded": float(recorded[row, j]),
                "fresh": float(fresh[row, j]),
                "validation": summary.validation_mean(ob.name),
            },
        }
    out["meet_rule"] = {
        "recorded": int(domain.meets_stop(recorded).sum()),
        "fresh": int(domain.meets_stop(fresh).sum()),
    }
    return out


MD_HEAD = """# Final populations replayed on fresh episodes

`python tools/rescore_population.py RUN ...` (written by `--md`). Every individual of each run's last
population plays the run's validation episodes (fresh training-range episodes, the same for all of them).
*Recorded*: the scores the individual kept from the episodes it was born on (the paper's protocol evaluates
only offspring). *Fresh*: its mean on the validation episodes. The final network's fresh score is its
validation score, printed in brackets from `summary.json` as a check. *Distinct*: how many different genomes
the population holds; a child that crossover and mutation left unchanged is a clone of its parent with a
score of its own, and the final network is the copy the trainer chose (its recorded score is `summary.json`'s).

"""

FAIR_NOTE = """With `protocol=fair` (parents replayed on each generation's episodes) an individual's *recorded* scores
are those of the last generation's episodes, whether it was a parent or a child there.

"""


def protocols(runs: list[Path]) -> set[str]:
    """The protocols the runs were trained with (the ``protocol`` of their summary.json: a committed run's, or a
    run directory's final/summary.json)."""
    found = set()
    for run in map(ROOT.joinpath, runs):  # an absolute path stays itself
        for path in (run / "summary.json", run / "final" / "summary.json"):
            if path.is_file():  # a merged row's run may be gone from this machine
                found.add(json.loads(path.read_text()).get("protocol", "paper"))
                break
    return found


def table(results: list[dict]) -> str:
    lines = [
        "| run | objective | median recorded / fresh | best recorded: its fresh score | best fresh: its recorded "
        "score | Spearman (recorded, fresh) | final network: recorded / fresh (validation) | meet the rule: "
        "recorded / fresh | distinct |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for name, o in r["objectives"].items():
            f = o["final"]
            lines.append(
                f"| {r['arch']} seed {r['seed']} | {name} ({o['sense']}) | {o['recorded_median']:.2f} / "
                f"{o['fresh_median']:.2f} | {o['best_recorded']['recorded']:.2f}: "
                f"{o['best_recorded']['fresh']:.2f} | {o['best_fresh']['fresh']:.2f}: "
                f"{o['best_fresh']['recorded']:.2f} | {o['spearman']:.2f} | {f['recorded']:.2f} / "
                f"{f['fresh']:.2f} ({f['validation']:.2f}) | {r['meet_rule']['recorded']} / "
                f"{r['meet_rule']['fresh']} of {r['population']} | {r['distinct_genomes']} |"
            )
    return "\n".join(lines)


def merged(old: list[dict], new: list[dict]) -> list[dict]:
    """The rows of ``old`` whose run is not in ``new``, and ``new``'s, in the order of their run paths (as a
    full rescore of the sorted runs writes them), so adding one run gives the table a full rescore would give."""
    given = {r["run"] for r in new}
    return sorted([r for r in old if r["run"] not in given] + new, key=lambda r: Path(r["run"]))


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, help="finished evolved run directories (final/population.npz)")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    ap.add_argument("--md", type=Path, help="also write the table here, with what its columns mean")
    ap.add_argument("--workers", type=int, default=1, help="processes (0: one per core)")
    ap.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows already in --json for the runs not given (replay only the given ones); "
        "--md then gets every row",
    )
    args = ap.parse_args(argv)
    if args.merge and not args.json:
        ap.error("--merge needs --json: the table to merge the given runs into")
    old = []
    if args.merge and args.json.exists():
        try:
            old = json.loads(args.json.read_text())
            if not isinstance(old, list) or not all(isinstance(r, dict) and isinstance(r.get("run"), str) for r in old):
                raise ValueError("a list of rows, each with its run, is expected")
            table(old)  # every row must render: checked before any replay
        except (ValueError, RecursionError, KeyError, TypeError, AttributeError) as err:
            raise SystemExit(
                f"error: {args.json} is not a rescore table ({type(err).__name__}: {str(err)[:100]}); fix it or "
                "rescore every run without --merge"
            ) from None
    try:
        results = [rescore(run, args.workers) for run in args.runs]
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None
    if args.merge:
        results = merged(old, results)
    print(table(results))
    from cskill.checkpoint import CheckpointError, write_atomic

    try:
        if args.md:
            note = FAIR_NOTE if "fair" in protocols([r["run"] for r in results]) else ""
            write_atomic(args.md, (MD_HEAD + note + table(results) + "\n").encode(), what="rescore table")
        if args.json:
            write_atomic(args.json, json.dumps(results, indent=2).encode(), what="rescore numbers")
    except CheckpointError as err:
        raise SystemExit(f"error: {err}") from None
    return results


if __name__ == "__main__":
    main()
