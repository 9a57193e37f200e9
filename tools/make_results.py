"""Rebuild every study in results/ from the committed networks: ``make results``.

For each folder with finished runs in ``results/FOLDER/ARCH_seedN/`` (network.pt and
summary.json, copied there by tools/collect_results.py; the folder is the domain's name
or a variant such as ``drive_long``) this runs the generalization study with the
domain file's current study settings (``+domain=DOMAIN``) and the game the runs were trained on
(their ``domain.env_kwargs``, e.g. Flappy Ball's ``rules``), runs whose
rule was not met included (reported as their own groups), into
``results/DOMAIN/study/`` (the full grid) and ``results/DOMAIN/study_small/`` (a
3-step grid, one episode per point: what ``tests/test_results.py`` recomputes and
compares with the committed ``stats.json``), and ``results/DOMAIN/rescored.md`` (each run's final population
replayed on its validation episodes, ``tools/rescore_population.py``).

    python tools/make_results.py [DOMAIN ...] [--small-only]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
sys.path.insert(0, str(ROOT / "tools"))  # forest.py beside this file
SMALL = ["grid_steps=3", "episodes=1", "bootstrap=1000", "workers=1"]  # one worker: the same batches anywhere
VOLATILE = ("evaluation_seconds", "total_seconds")  # wall-clock fields, not results


# folders of runs that ablate another folder's protocol: studied with it, as the groups ARCH@NAME
ABLATIONS = {"fb": {"public": "fb_public", "fair": "fb_fair"}}


TUNING = "_tune_"  # folders of tuning runs (DOMAIN_tune_SETTING): they choose a setting on validation episodes only
# folders of a campaign still under way: studied once all their planned runs are in (results/README.md says which)
PENDING = ("ll_deap",)


def domains() -> list[str]:
    """The folders of results/ that get a study of their own (an ablation's folder is studied with its main one;
    a tuning folder never is: its runs never see the test grid)."""
    inside = {f for ab in ABLATIONS.values() for f in ab.values()}
    return sorted(
        p.name
        for p in RESULTS.iterdir()
        if p.is_dir()
        and p.name not in inside
        and TUNING not in p.name
        and p.name not in PENDING
        and (list(p.glob("*_seed*/network.pt")) or list(p.glob("*_seed*/agent.pt")))
    )


def ablations_of(folder: str) -> list[str]:
    """The ``ablations=`` override of a folder's study: its ablation folders that hold runs."""
    have = {
        name: f"{RESULTS / sub}/*_seed*"
        for name, sub in ABLATIONS.get(folder, {}).items()
        if list((RESULTS / sub).glob("*_seed*/summary.json"))
    }
    return ["ablations={" + ", ".join(f"{k}: '{v}'" for k, v in have.items()) + "}"] if have else []


def studied() -> list[str]:
    """The folders of results/ with a committed study."""
    return sorted({p.relative_to(RESULTS).parts[0] for p in RESULTS.glob("*/study*/**/stats.json")})


def domain_of(folder: str) -> str:
    """The domain the runs in results/FOLDER were trained on (a folder may hold a variant, e.g. drive_long)."""
    from cskill.summary import RunSummary

    return RunSummary.read(sorted((RESULTS / folder).glob("*_seed*/summary.json"))[0]).domain


def game_of(folder: str) -> list[str]:
    """The env kwargs the runs in results/FOLDER were trained with (Flappy Ball's ``rules``), as overrides, so
    the study plays the game they played whatever the domain file's default is now."""
    import yaml

    seen = {
        json.dumps(yaml.safe_load(p.read_text())["domain"].get("env_kwargs") or {}, sort_keys=True)
        for p in sorted((RESULTS / folder).glob("*_seed*/config.yaml"))
    }
    if len(seen) != 1:
        raise SystemExit(
            f"results/{folder}: its runs were trained with different env kwargs {sorted(seen)}; a study plays one game"
        )
    return [f"domain.env_kwargs.{k}={v}" for k, v in json.loads(seen.pop()).items()]


def study(folder: str, out: Path, extra: list[str], cache: Path, episode_cache: Path | None = None) -> None:
    """One study of results/FOLDER into ``out``; ``episode_cache`` None plays every episode again."""
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    cmd = [
        sys.executable,
        "generalize.py",
        f"runs={RESULTS / folder}/*_seed*",
        *ablations_of(folder),
        f"+domain={domain_of(folder)}",
        *game_of(folder),
        f"out={tmp}",
        "include_unfinished=true",
        "progress=false",
        "animate=false",
        f"reference_cache={cache}",
        f"episode_cache={episode_cache if episode_cache is not None else 'null'}",
        *extra,
    ]
    subprocess.run(cmd, cwd=ROOT, check=True)
    for p in tmp.rglob("*"):  # keep what is small and readable; the per-episode tables and TensorBoard stay out
        if p.is_file() and (p.suffix in (".npz", ".gif") or "tb" in p.relative_to(tmp).parts):
            p.unlink()
    for p in sorted(tmp.rglob("tb"), reverse=True):
        shutil.rmtree(p, ignore_errors=True)
    for p in tmp.rglob("*.md"):
        p.write_text(p.read_text().replace(str(ROOT) + "/", ""))
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)


def stable(stats: dict) -> dict:
    """A stats.json without its wall-clock fields (what must be reproduced exactly)."""
    return {k: v for k, v in stats.items() if k not in VOLATILE}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("domains", nargs="*", help="default: every domain with runs in results/")
    ap.add_argument("--small-only", action="store_true", help="only the 3-step grid (a few minutes)")
    ap.add_argument(
        "--cache",
        default=str(ROOT / "runs" / "cache" / "references"),
        help="where the reference controllers' results are kept",
    )
    ap.add_argument(
        "--episode-cache",
        default=str(ROOT / "runs" / "cache" / "episodes"),
        help="where each network's study episodes are kept once played, so an interrupted rebuild "
        "resumes ('none': play everything again)",
    )
    ap.add_argument(
        "--claims-only",
        action="store_true",
        help="recompute only the claim tables (verdicts, power) of the committed studies from their stats.json",
    )
    args = ap.parse_args(argv)
    if args.claims_only:
        for folder in args.domains or studied():
            for path in refresh_claims(folder):
                print(f"{path.relative_to(ROOT)}: claim tables recomputed")
        write_forest()
        return
    episodes = None if args.episode_cache.lower() == "none" else Path(args.episode_cache)
    for domain in args.domains or domains():
        study(domain, RESULTS / domain / "study_small", SMALL, Path(args.cache), episodes)
        if not args.small_only:
            study(domain, RESULTS / domain / "study", [], Path(args.cache), episodes)
        print(f"{domain}: results/{domain}/study{'_small' if args.small_only else ''} rebuilt")
        for folder in [domain, *ABLATIONS.get(domain, {}).values()]:
            if not args.small_only and rescore(folder):
                print(f"{folder}: results/{folder}/rescored.md rebuilt")
    if not args.small_only:
        write_forest()


FOREST = RESULTS / "forest.png"


def write_forest() -> None:
    """results/forest.png: every CS vs ablation difference of the current studies (tools/forest.py)."""
    import forest

    forest.plot(forest.rows(), FOREST)
    print(f"{FOREST.relative_to(ROOT)} rebuilt")


def refresh_claims(folder: str) -> list[Path]:
    """Recompute the claim tables of every committed study of results/FOLDER from its own stats.json (they are a
    function of its seed summaries and seed tests alone, :func:`cskill.study.stats.claim`), and put them into
    its stats.json and report.md: what the whole study would write, without playing an episode."""
    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.study.pipeline import dump_json
    from cskill.study.report import CLAIM_HEADING, claim_lines
    from cskill.study.results import StudyResults
    from cskill.study.stats import claim

    domain = Domain(load_domain(domain_of(folder)))
    done = []
    for path in sorted((RESULTS / folder).glob("study*/**/stats.json")):
        st = json.loads(path.read_text())
        st["claim"] = claim(st, domain)
        dump_json(path, st)
        md = path.with_name("report.md")
        if md.exists():
            text = md.read_text()
            start = text.index(CLAIM_HEADING)
            end = text.find("\n## ", start + len(CLAIM_HEADING))
            section = "\n".join(claim_lines(StudyResults.from_dict(st, path))).strip("\n")
            md.write_text(text[:start] + section + ("\n" + text[end:] if end >= 0 else "\n"))
        done.append(path)
    return done


def rescore(folder: str) -> bool:
    """results/FOLDER/rescored.{md,json}: the committed final populations replayed on their validation episodes."""
    runs = sorted(p.parent for p in (RESULTS / folder).glob("*_seed*/population.npz"))
    if runs:
        out = RESULTS / folder
        subprocess.run(
            [
                sys.executable,
                str(ROOT / "tools" / "rescore_population.py"),
                *map(str, runs),
                "--md",
                str(out / "rescored.md"),
                "--json",
                str(out / "rescored.json"),
            ],
            cwd=ROOT,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    return bool(runs)


if __name__ == "__main__":
    main()
