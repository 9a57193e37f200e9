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

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from cskill.config import CONF_DIR, register

register()


def prepare(cfg):
    """Check everything before a file is written: settings, networks, domain; returns (nets, domain, tasks).

    ``tasks`` maps each study variant's name ("" when the domain has none) to its task set.
    """
    from cskill.checks import check_study
    from cskill.config import DomainConfig
    from cskill.domain import Domain
    from cskill.study.grid import study_tasks, study_variants
    from cskill.study.runs import load_ablations, load_networks
    from cskill.trust import trusted_domain

    check_study(cfg)
    runs = cfg.runs if isinstance(cfg.runs, list) else [cfg.runs]
    nets = load_networks(runs, cfg.include_unfinished)
    if not nets:
        raise ValueError("no runs given; pass runs=[DIR,...] or a glob such as runs='runs/fb/*/seed*'")
    more = load_ablations(cfg.ablations, cfg.include_unfinished)
    twice = sorted({str(n.run) for n in nets} & {str(n.run) for n in more})
    if twice:
        raise ValueError(f"{twice[0]} is both in runs= and in ablations=; a run belongs to one protocol")
    nets += more
    # what the study plays comes from the installed domain files (or the command line), never from a file
    given = (
        cfg.domain if isinstance(cfg.domain, DomainConfig) else OmegaConf.to_object(cfg.domain) if cfg.domain else None
    )
    chosen = trusted_domain(nets[0].domain, given, source=nets[0].run)
    for net in nets[1:]:
        trusted_domain(net.domain, chosen, source=net.run)
    domain = Domain(chosen)
    from cskill.config import ConfigError
    from cskill.limits import study_size_errors

    too_big = study_size_errors(chosen, cfg.grid_steps, cfg.episodes, len(nets), "grid_steps / episodes")
    if too_big:  # checked before a single array is allocated
        raise ConfigError(too_big[0])
    return (
        nets,
        domain,
        {
            name: study_tasks(domain, cfg.seed, cfg.grid_steps, cfg.episodes, options)
            for name, options in study_variants(domain).items()
        },
    )


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="generalize")
def main(cfg: DictConfig) -> dict:

    if OmegaConf.is_missing(cfg, "runs"):
        sys.exit(
            "No runs given: a study tests finished runs. Pass runs=[DIR,...] or a glob, e.g.:\n"
            "  python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0]'   or   runs='runs/sweeps/DATE/*'"
        )
    return run_study(OmegaConf.to_object(cfg))


def run_study(cfg) -> dict:
    """The study of a composed ``StudyConfig``: its inputs checked, then ``out`` locked and written (what the
    command and :func:`cskill.study` run); a refusal exits with its one line."""
    from cskill.checkpoint import fix_for
    from cskill.run import RunDirBusy, RunLock
    from cskill.trust import SymlinkInRunDir

    try:
        nets, domain, tasks = prepare(cfg)
    except (FileNotFoundError, ValueError) as err:
        sys.exit(f"error: {err}")
    out = Path(cfg.out)
    if out.exists() and not out.is_dir():
        sys.exit(f"error: out={out} is a file, not a directory; choose another out=")
    lock = RunLock(out, choose="out=")
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock.__enter__()  # one writer per study directory: a second study on the same out= is refused at once
    except (RunDirBusy, SymlinkInRunDir) as err:
        sys.exit(f"error: {err}")
    except OSError as err:
        sys.exit(f"error: cannot write the study into out={out} ({err.strerror or err}); {fix_for(err)}")
    try:
        return _run(cfg, nets, domain, tasks, out)
    finally:
        lock.__exit__(None, None, None)


def _run(cfg, nets, domain, tasks, out: Path) -> dict:
    from tqdm import tqdm

    from cskill.checkpoint import CheckpointError
    from cskill.evaluation import make_evaluator
    from cskill.run import interruptible
    from cskill.study import pipeline

    try:
        evaluator = make_evaluator(domain, cfg.workers, cfg.evaluator)
    except RuntimeError as err:  # EvaluatorError: no cluster there
        sys.exit(f"error: {err}")
    interrupted, results = False, {}
    try:
        with interruptible() as stop:  # SIGTERM stops as Ctrl-C does, wherever it lands
            for name, variant in tasks.items():
                where = out / name if name else out
                print(
                    f"{len(nets)} networks x {variant.n_episodes} test episodes ({variant.n_tasks} grid points x "
                    f"{variant.seeds.shape[1]}{', ' + name if name else ''}) -> {where}",
                    flush=True,
                )
                with tqdm(total=variant.n_tasks * len(nets), unit="task", disable=not cfg.progress) as bar:

                    def done(n: int) -> None:  # after each batch: a dropped signal stops the study here
                        bar.update(n)
                        stop.check()

                    results[name] = pipeline.run(nets, domain, variant, evaluator, where, cfg, done)
            if len(results) > 1:
                pipeline.write_index(out, domain, results)
    except KeyboardInterrupt:
        interrupted = True
        sys.exit(f"\ninterrupted: {out} is incomplete (it holds {pipeline.MARKER}); run the study again")
    except CheckpointError as err:  # a write that failed (a full disk): the files before it are whole
        interrupted = True
        sys.exit(f"error: {err}")
    finally:
        evaluator.close(force=interrupted)
    for name, result in results.items():
        print((f"[{name}] " if name else "") + result["headline"])
    figures = sorted(p.relative_to(out) for p in out.rglob("*.png"))
    print(f"report: {out / 'report.md'}  ({len(figures)} figures beside it, e.g. {figures[0] if figures else '-'})")
    print(f"TensorBoard:   tensorboard --logdir {out}   (the figures as images)")
    return results[""] if list(results) == [""] else results


def entry() -> None:
    """The command's entry point (also the console script): every key must be a setting (one line, before
    anything is written), then the Hydra app."""
    from cskill.cli import check_keys, domain_files
    from cskill.config import StudyConfig

    sys.argv[1:] = domain_files(sys.argv[1:])
    check_keys(sys.argv[1:], StudyConfig)
    main()


if __name__ == "__main__":
    entry()
