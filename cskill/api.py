"""The package from Python: train, study generalization, load a network, score networks on fresh episodes.

Each function does what its command does, with the same settings (``KEY=VALUE`` strings, as on the command
line, composed by Hydra from ``conf/``), the same checks and the same files::

    import cskill

    summary = cskill.train("fb", "evolution.generations=3", "evolution.population=8", out="runs/api-fb")
    net = cskill.load_network("runs/api-fb")  # a torch.nn.Module
    scores = cskill.score(["runs/api-fb"], episodes=10)
    result = cskill.generalize(["runs/api-fb"], "grid_steps=2", "episodes=1", "include_unfinished=true")

A bad setting raises :class:`cskill.config.ConfigError` with the command's one-line message, before anything is
written; running :func:`train` again with the same ``out`` resumes the run from its checkpoint.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from cskill.config import ConfigError

if TYPE_CHECKING:
    from cskill.summary import RunSummary


def _compose(command: str, overrides: list[str], schema: type):
    """The command's config as Hydra composes it from ``conf/`` and these overrides (checked keys first)."""
    from cskill.cli import key_errors, resolve_domains
    from cskill.config import compose_conf, register

    register()
    overrides = resolve_domains(list(overrides))
    errors = key_errors(overrides, schema)
    if errors:
        raise ConfigError(errors[0])
    try:
        return compose_conf(command, overrides, job_name=command), overrides
    except ConfigError as err:
        raise ConfigError(f"{command}: {err}") from None


def train(domain: str, *overrides: str, out: str | Path | None = None) -> RunSummary:
    """Evolve networks on ``domain`` (a domain's name or the path of a domain file) as ``train.py`` does; returns
    the run's summary (``final/summary.json``). ``out``: the run directory (default, as the command's:
    ``runs/DOMAIN/ARCH/seedN``); an existing run there is resumed."""
    from omegaconf import OmegaConf

    from cskill.checks import command_line_keys
    from cskill.config import TrainConfig
    from cskill.trainer import Trainer

    cfg, args = _compose("train", [f"+domain={domain}", *overrides], TrainConfig)
    run_dir = Path(out) if out is not None else Path("runs") / cfg.domain.name / cfg.arch / f"seed{cfg.seed}"
    files = {"config.yaml": OmegaConf.to_yaml(cfg, resolve=True), "overrides.yaml": OmegaConf.to_yaml(args)}
    return Trainer(OmegaConf.to_object(cfg), run_dir, files, command_line_keys(args)).run()


def generalize(runs: list[str | Path], *overrides: str, out: str | Path | None = None) -> dict[str, Any]:
    """The generalization study of these run directories (glob patterns allowed) as ``generalize.py`` does; returns
    its results (``stats.json``'s content with the headline). ``out``: where its report, figures and tables go
    (default, as the command's: ``runs/study/DATE``)."""
    from omegaconf import OmegaConf

    from cskill.cli import study as command
    from cskill.config import StudyConfig

    cfg, _ = _compose("generalize", list(overrides), StudyConfig)
    cfg.runs = [str(r) for r in runs]
    if out is not None:
        cfg.out = str(out)
    try:
        return command.run_study(OmegaConf.to_object(cfg))
    except SystemExit as err:  # the command's one-line refusal
        raise ConfigError(str(err.code).removeprefix("error: ")) from None


def score(
    runs: list[str | Path],
    episodes: int = 100,
    params: dict[str, float] | None = None,
    seed: int = 2026,
    workers: int = 0,
) -> dict[str, Any]:
    """Score the final networks of these runs on fresh episodes at one parameter point (``params``, the others
    nominal), as ``python -m cskill.evaluate`` does; returns each network's mean scores."""
    import cskill.evaluate as command

    argv = [*map(str, runs), "--episodes", str(episodes), "--seed", str(seed), "--workers", str(workers)]
    for name, value in (params or {}).items():
        argv += ["--param", f"{name}={value}"]
    try:
        return command.main(argv)
    except SystemExit as err:
        raise ConfigError(str(err.code).removeprefix("error: ")) from None


def load_network(run: str | Path):
    """The final network of a run (its directory, or the ``network.pt`` file) as a ``torch.nn.Module``
    (:class:`cskill.networks.ContextSkillNet`), read without unpickling and checked against its genome."""
    from cskill.network_file import load_network as load
    from cskill.network_file import run_files

    path = Path(run)
    return load(path if path.is_file() else run_files(path)[0])


__all__ = ["generalize", "load_network", "score", "train"]
