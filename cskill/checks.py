"""Value checks of every config: what a setting may be, all problems at once, each named by its key, before
any file is written; and how a domain file's own blocks meet the command line (command line > domain file >
defaults)."""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

from cskill.config import (
    ARCH_ALGOS,
    Algo,
    Arch,
    BaselineConfig,
    ConfigError,
    DomainConfig,
    EvaluatorConfig,
    StudyConfig,
    TrainConfig,
    plain,
)
from cskill.limits import (
    MAX_GENE,
    MAX_LSTM,
    MAX_STACK,
    agent_size_errors,
    episodes_errors,
    study_size_errors,
)
from envs.wrappers import parse_step_stat


def _need(errors: list[str], ok: bool, key: str, value: Any, allowed: str) -> None:
    if not ok:
        errors.append(f"{key}={value!r}: {allowed}")


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def domain_errors(d: DomainConfig, prefix: str = "domain.") -> list[str]:
    """What is wrong with a domain's values (the env-dependent checks are in :class:`~cskill.domain.Domain`)."""
    e: list[str] = []
    for name, p in d.parameters.items():
        key = f"{prefix}parameters.{name}"
        for part in ("train", "general"):
            r = getattr(p, part)
            _need(
                e,
                len(r) == 2 and all(map(_finite, r)) and r[0] <= r[1],
                f"{key}.{part}",
                r,
                "must be [low, high] with finite low <= high",
            )
        if len(p.train) == 2 and len(p.general) == 2:
            _need(
                e,
                p.general[0] <= p.train[0] and p.train[1] <= p.general[1],
                f"{key}.general",
                p.general,
                f"must contain the training range {p.train}",
            )
        _need(e, p.grid_steps >= 1, f"{key}.grid_steps", p.grid_steps, "must be >= 1")
    _need(
        e,
        len(d.objectives) == 2,
        f"{prefix}objectives",
        [o.name for o in d.objectives],
        "needs exactly 2 objectives (f0 safety, f1 performance)",
    )
    names = [o.name for o in d.objectives]
    for i, src in enumerate([o.source for o in d.objectives] + [m.source for m in d.metrics]):
        _need(
            e,
            src in ("return", "length") or (src.startswith("info:") and len(src) > 5) or parse_step_stat(src),
            f"{prefix}objectives/metrics[{i}].source",
            src,
            "must be 'return', 'length', 'info:KEY' or a step statistic REDUCE:FIELD[I] (e.g. mean_abs:obs[0]; "
            "REDUCE mean, mean_abs, mean_sq or max_abs; FIELD obs or action)",
        )
    for o in d.objectives:
        _need(e, _finite(o.hv_ref), f"{prefix}objectives.{o.name}.hv_ref", o.hv_ref, "must be finite")
    for part in ("stop", "safety", "feasible"):
        for r in getattr(d, part):
            _need(e, r.objective in names, f"{prefix}{part}.objective", r.objective, f"must be one of {names}")
            _need(e, _finite(r.value), f"{prefix}{part}.value", r.value, "must be finite")
    _need(e, d.episodes_per_task >= 1, f"{prefix}episodes_per_task", d.episodes_per_task, "must be >= 1")
    _need(e, d.general_episodes >= 1, f"{prefix}general_episodes", d.general_episodes, "must be >= 1")
    _need(e, d.tasks_per_parameter >= 1, f"{prefix}tasks_per_parameter", d.tasks_per_parameter, "must be >= 1")
    lengths = {len(v) for v in d.episode_variants.values()}
    _need(
        e,
        len(lengths) <= 1 and 0 not in lengths,
        f"{prefix}episode_variants",
        d.episode_variants,
        "must map option names to non-empty lists of equal length",
    )
    _need(
        e,
        len(d.selection_weights) == 2 and all(_finite(w) and w > 0 for w in d.selection_weights),
        f"{prefix}selection_weights",
        d.selection_weights,
        "must be two positive numbers",
    )
    for k, v in d.behaviour.task.items():
        _need(e, k in d.parameters, f"{prefix}behaviour.task.{k}", v, f"names no parameter of {list(d.parameters)}")
    return e


def evaluator_errors(ev: EvaluatorConfig) -> list[str]:
    """What is wrong with an evaluator's settings."""
    e: list[str] = []
    _need(e, ev.num_actors is None or ev.num_actors >= 1, "evaluator.num_actors", ev.num_actors, "must be >= 1")
    _need(
        e,
        _finite(ev.cpus_per_actor) and ev.cpus_per_actor > 0,
        "evaluator.cpus_per_actor",
        ev.cpus_per_actor,
        "must be > 0",
    )
    _need(
        e,
        ev.recycle_after >= 0,
        "evaluator.recycle_after",
        ev.recycle_after,
        "must be >= 0 (evaluations between restarts of the worker processes; 0 = never)",
    )
    return e


def _apply(
    overrides: dict,
    target: Any,
    key: str,
    fixed: tuple[str, ...] = (),
    given: frozenset[str] = frozenset(),
    block: str = "",
) -> list[str]:
    """Set ``overrides`` (a domain's own settings, ``domain.KEY``) on the dataclass ``target``, except those the
    command line set (``given``: its keys, e.g. ``evolution.population``): command line > domain file >
    defaults. Returns the keys applied."""
    known = {f.name for f in dataclasses.fields(target)} - set(fixed)
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f"domain.{key}: unknown key(s) {unknown}; known: {sorted(known)}")
    applied = []
    for name, value in overrides.items():
        if f"{block}.{name}" not in given:
            setattr(target, name, value)
            applied.append(name)
    return applied


def command_line_keys(overrides: list[str]) -> frozenset[str]:
    """The keys a Hydra command line sets, in every override form: ``evolution.population=8`` ->
    ``evolution.population``; ``evolution={population:8,generations:1}`` -> both nested keys (and
    ``evolution``); ``+key=...``, ``++key=...`` and ``~key`` name ``key``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    keys: set[str] = set()
    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except Exception:  # Hydra refuses what it cannot parse before this runs; a plain reading as a fallback
        return frozenset(o.split("=", 1)[0].lstrip("+~") for o in overrides if "=" in o)
    for o in parsed:
        key = o.key_or_group
        keys.add(key)
        try:
            value = o.value()
        except Exception:
            continue
        keys.update(_nested_keys(value, key))
    return frozenset(keys)


def _nested_keys(value: Any, where: str) -> list[str]:
    if isinstance(value, dict):
        return [w for k, v in value.items() for w in [f"{where}.{k}", *_nested_keys(v, f"{where}.{k}")]]
    return []


def _changed_keys(obj: Any, default: Any, where: str) -> set[str]:
    """The keys of a Python caller's config whose values differ from ``default``'s (what the caller set)."""
    a, b = plain(obj), plain(default)
    return {f"{where}.{k}" for k in a if a.get(k) != b.get(k)}


def resolve_train(cfg: TrainConfig, given: frozenset[str] | None = None) -> TrainConfig:
    """The training config to run: a copy of ``cfg`` with the domain's own evolution settings
    (``domain.evolution``) where ``given`` did not set them. Command line > domain file > defaults.

    ``given``: the keys the command line set (:func:`command_line_keys`); None for a Python caller, whose
    settings are every evolution value that differs from the schema's default."""
    from cskill.config import EvolutionConfig

    out = copy.deepcopy(cfg)
    if given is None:
        given = frozenset(_changed_keys(cfg.evolution, EvolutionConfig(), "evolution"))
    _apply(out.domain.evolution, out.evolution, "evolution", given=given, block="evolution")
    return out


def nonfinite_numbers(data: Any, where: str = "") -> list[str]:
    """The keys of every NaN or infinite number in a plain config (no setting may be one)."""
    if isinstance(data, dict):
        return [w for k, v in data.items() for w in nonfinite_numbers(v, f"{where}.{k}" if where else str(k))]
    if isinstance(data, (list, tuple)):
        return [w for i, v in enumerate(data) for w in nonfinite_numbers(v, f"{where}[{i}]")]
    if isinstance(data, float) and not math.isfinite(data):
        return [f"{where}: {data} is not a finite number"]
    return []


MAX_SEED = 2**63 - 1


def seed_errors(seed: Any, key: str = "seed") -> list[str]:
    """A message when a seed is not an integer in [0, 2^63)."""
    ok = isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED
    return [] if ok else [f"{key}: {seed!r} must be an integer in [0, 2^63 - 1] (numpy seeds are non-negative)"]


def check_train(cfg: TrainConfig) -> None:
    """Refuse a training config with any value it may not have (all problems at once). A pure check: it changes
    nothing (:func:`resolve_train` puts the domain's own settings in first)."""
    _apply(cfg.domain.evolution, copy.deepcopy(cfg.evolution), "evolution", block="evolution")  # unknown keys
    ev, log = cfg.evolution, cfg.log
    e = nonfinite_numbers(plain(cfg)) + seed_errors(cfg.seed)
    _need(
        e,
        ev.population >= 4 and ev.population % 2 == 0,
        "evolution.population",
        ev.population,
        "must be an even number >= 4 (offspring come in pairs)",
    )
    _need(e, ev.generations >= 1, "evolution.generations", ev.generations, "must be >= 1")
    for key in ("crossover_prob", "crossover_prob_var"):
        v = getattr(ev, key)
        _need(e, _finite(v) and 0.0 <= v <= 1.0, f"evolution.{key}", v, "is a probability: must be in [0, 1]")
    for key in ("crossover_eta", "mutation_eta"):
        v = getattr(ev, key)
        _need(e, _finite(v) and v >= 0.0, f"evolution.{key}", v, "is a distribution index: must be >= 0")
    _need(
        e,
        _finite(ev.gene_bound) and 0 < ev.gene_bound <= MAX_GENE,
        "evolution.gene_bound",
        ev.gene_bound,
        f"must be in (0, {MAX_GENE:g}] (genes live in [-bound, bound], as float32)",
    )
    _need(
        e,
        _finite(ev.init_std) and 0 < ev.init_std <= MAX_GENE,
        "evolution.init_std",
        ev.init_std,
        f"must be in (0, {MAX_GENE:g}] (genes are float32)",
    )
    _need(e, cfg.workers >= 0, "workers", cfg.workers, "must be >= 0 (0 = one process per core, 1 = in-process)")
    e += evaluator_errors(cfg.evaluator)
    e += episodes_errors(cfg.validation_episodes, "validation_episodes")
    for key in ("checkpoint_every", "pareto_image_every", "tables_every", "print_every"):
        v = getattr(log, key)
        _need(e, v >= 1, f"log.{key}", v, "must be >= 1 (a number of generations)")
    e += domain_errors(cfg.domain)
    if not any(k.startswith("domain.parameters") for k in e):
        e += study_size_errors(cfg.domain, None, None, 1, "domain.parameters.*.grid_steps")
    if e:
        raise ConfigError("invalid settings:\n  " + "\n  ".join(e))


def check_study(cfg: StudyConfig) -> None:
    """Refuse a study config with a value it may not have (all problems at once)."""
    e: list[str] = seed_errors(cfg.seed)
    _need(e, cfg.workers >= 0, "workers", cfg.workers, "must be >= 0 (0 = one process per core)")
    _need(e, cfg.grid_steps is None or cfg.grid_steps >= 1, "grid_steps", cfg.grid_steps, "must be >= 1")
    _need(e, cfg.episodes is None or cfg.episodes >= 1, "episodes", cfg.episodes, "must be >= 1")
    e += evaluator_errors(cfg.evaluator)
    _need(e, cfg.bootstrap >= 100, "bootstrap", cfg.bootstrap, "must be >= 100 resamples")
    if e:
        raise ConfigError("invalid settings:\n  " + "\n  ".join(e))


def resolve_baseline(cfg: BaselineConfig, given: frozenset[str] | None = None) -> tuple[BaselineConfig, list[str]]:
    """(a copy of ``cfg`` with the domain's own baseline settings (``domain.baseline``) in ``algo`` where
    ``given`` did not set them, the keys applied). ``given`` None (a Python caller): every algo value that
    differs from the installed algo file of its kind counts as set."""
    out = copy.deepcopy(cfg)
    if given is None:
        given = frozenset(_changed_keys(cfg.algo, _algo_defaults(cfg.algo), "algo"))
    applied = _apply(out.domain.baseline, out.algo, "baseline", fixed=("name", "kind"), given=given, block="algo")
    return out, applied


def _algo_defaults(algo: Any) -> Any:
    """The installed algo file of ``algo``'s kind, as ``load_algo`` gives it (the schema's defaults if none)."""
    from cskill.config import AlgoConfig, available, load_algo

    for name in available("algo"):
        try:
            cand = load_algo(name, arch=algo.arch or None) if algo.kind.value in ARCH_ALGOS else load_algo(name)
        except ValueError:
            continue
        if cand.kind is algo.kind:
            return cand
    return AlgoConfig(name=algo.name, kind=algo.kind)


def algo_size_errors(a: Any, key: str = "algo") -> list[str]:
    """Bounds on an agent's sizes read before anything is built (a config or an agent file)."""
    e: list[str] = []
    _need(e, 1 <= a.n_stack <= MAX_STACK, f"{key}.n_stack", a.n_stack, f"must be in [1, {MAX_STACK}]")
    _need(e, 1 <= a.lstm_hidden_size <= MAX_LSTM, f"{key}.lstm_hidden_size", a.lstm_hidden_size, f"in [1, {MAX_LSTM}]")
    return e


def check_baseline(cfg: BaselineConfig) -> None:
    """Refuse a baseline config with any value it may not have (all problems at once). A pure check: it changes
    nothing (:func:`resolve_baseline` puts the domain's own settings in first)."""
    _apply(cfg.domain.baseline, copy.deepcopy(cfg.algo), "baseline", fixed=("name", "kind"), block="algo")
    a = cfg.algo
    e = nonfinite_numbers(plain(cfg)) + seed_errors(cfg.seed)
    _need(e, cfg.n_envs >= 1, "n_envs", cfg.n_envs, "must be >= 1")
    for key in ("total_timesteps", "check_every", "checkpoint_every"):
        _need(e, getattr(cfg, key) >= 1, key, getattr(cfg, key), "must be >= 1")
    e += episodes_errors(cfg.validation_episodes, "validation_episodes")
    e += algo_size_errors(a)
    for key in ("n_steps", "n_epochs"):  # n_stack and lstm_hidden_size: algo_size_errors
        _need(e, getattr(a, key) >= 1, f"algo.{key}", getattr(a, key), "must be >= 1")
    _need(
        e,
        a.batch_size >= 2 and a.batch_size <= a.n_steps * cfg.n_envs,
        "algo.batch_size",
        a.batch_size,
        f"must be in 2..n_steps x n_envs ({a.n_steps * cfg.n_envs})",
    )
    _need(
        e,
        a.kind is not Algo.recurrent_ppo or a.n_stack == 1,
        "algo.n_stack",
        a.n_stack,
        "must be 1 for recurrent_ppo (its LSTM is the memory)",
    )
    if a.kind.value in ARCH_ALGOS:
        archs, k, prefix = [x.value for x in Arch], a.kind.value, ARCH_ALGOS[a.kind.value]
        _need(e, a.arch in archs, "arch", a.arch, f"must be one of {', '.join(archs)} for algo={k}")
        _need(e, a.name == f"{prefix}-{a.arch}", "algo.name", a.name, f"must be {prefix}-{a.arch} (its study group)")
        _need(e, a.n_stack == 1, "algo.n_stack", a.n_stack, f"must be 1 for {k} (its context is the memory)")
    else:
        _need(e, cfg.arch is None, "arch", cfg.arch, f"is for algo=rppo_arch; algo={a.name} has its own network")
    _need(e, all(h >= 1 for h in a.net_arch), "algo.net_arch", a.net_arch, "hidden sizes must be >= 1")
    if all(h >= 1 for h in a.net_arch):
        e += agent_size_errors(list(a.net_arch), 1, 1, int(a.lstm_hidden_size) if a.kind is Algo.recurrent_ppo else 0)
    for key in ("gamma", "gae_lambda"):
        v = getattr(a, key)
        _need(e, _finite(v) and 0.0 < v <= 1.0, f"algo.{key}", v, "must be in (0, 1]")
    for key in ("learning_rate", "clip_range"):
        v = getattr(a, key)
        _need(e, _finite(v) and v > 0.0, f"algo.{key}", v, "must be > 0")
    _need(e, _finite(a.ent_coef) and a.ent_coef >= 0.0, "algo.ent_coef", a.ent_coef, "must be >= 0")
    _need(
        e,
        not cfg.domain.episode_variants,
        "domain.episode_variants",
        dict(cfg.domain.episode_variants),
        "is not supported by the baselines yet (each drawn episode would have to be played once per variant)",
    )
    e += domain_errors(cfg.domain)
    if e:
        raise ConfigError("invalid settings:\n  " + "\n  ".join(e))
