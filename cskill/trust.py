"""What a file may decide: nothing that runs code. Settings read from a network or agent file are plain data
(never interpolated), and what is played comes from the installed domain files, never from a file."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from cskill.config import DomainConfig, available, load_domain, plain, typed


def _interpolations(data: Any, where: str = "") -> list[str]:
    if isinstance(data, dict):
        return [w for k, v in data.items() for w in _interpolations(v, f"{where}.{k}" if where else str(k))]
    if isinstance(data, (list, tuple)):
        return [w for i, v in enumerate(data) for w in _interpolations(v, f"{where}[{i}]")]
    return [where] if isinstance(data, str) and "${" in data else []


def typed_from_file(schema: type, data: Any, source: str) -> Any:
    """:func:`typed` for data read from a file: plain values only. A string holding an interpolation
    (``${...}``) is refused, never resolved, so a file cannot read the environment or call a resolver."""
    found = _interpolations(data)
    if found:
        raise ValueError(
            f"{source} holds interpolations ('${{...}}') at {', '.join(found[:5])}; a file's settings "
            "are plain data and are never resolved"
        )
    return typed(schema, data)


# what decides how a network plays and is scored: a file that differs from the installed domain in these is refused
PLAY_KEYS = ("env_id", "env_kwargs", "objectives", "metrics", "episode_variants", "memory_reset")
PHYSICAL_KEYS = ("bounds", "attribute")  # of each parameter: the env attribute it sets and the values it may take


def play_differences(embedded: DomainConfig, installed: DomainConfig) -> list[str]:
    """``KEY: file VALUE vs installed VALUE`` for each setting that decides play and differs."""
    a, b = plain(embedded), plain(installed)
    out = [f"domain.{k}: file {a.get(k)!r} vs installed {b.get(k)!r}" for k in PLAY_KEYS if a.get(k) != b.get(k)]
    # which attribute of the env a parameter sets, and its physical bounds, decide play too (the ranges do not)
    for name in sorted(set(a.get("parameters") or {}) | set(b.get("parameters") or {})):
        pa, pb = (a.get("parameters") or {}).get(name) or {}, (b.get("parameters") or {}).get(name) or {}
        for key in PHYSICAL_KEYS:
            if pa.get(key) != pb.get(key):
                out.append(f"domain.parameters.{name}.{key}: file {pa.get(key)!r} vs installed {pb.get(key)!r}")
    return out


def trusted_domain(embedded: DomainConfig, given: DomainConfig | None = None, source: str = "the file") -> DomainConfig:
    """The domain a network or agent file is played in: nothing in it that runs or imports code comes from the file.

    ``given`` (e.g. the study's ``+domain=NAME`` with its overrides) is used as it is. Without one, the file's own
    settings (plain data: its training ranges, episodes per task, ...) with the installed domain's references
    (import paths, never the file's). Either way it is refused, with the differences named, when the file's
    domain differs from the installed one (with the file's env kwargs: arguments to the installed env, such as a
    game variant) or from ``given`` in anything that decides play (``PLAY_KEYS``, the env id among them).
    """
    if given is None:
        try:
            installed = load_domain(closed_name(embedded.name, available("domain"), "domain.name", source))
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from None
        check = dataclasses.replace(installed, env_kwargs=dict(embedded.env_kwargs))
        _refuse_differences(embedded, check, source)
        if dict(embedded.env_kwargs) != dict(installed.env_kwargs):  # arguments the installed env may not take
            from cskill.domain import Domain

            try:
                Domain(check)
            except ValueError as err:
                raise ValueError(f"{source}: {err}") from None
        return dataclasses.replace(embedded, references=dict(installed.references))
    if given.name != embedded.name:
        raise ValueError(f"{source} was trained on {embedded.name!r}, not {given.name!r}")
    _refuse_differences(embedded, given, source)
    return given


def _refuse_differences(embedded: DomainConfig, against: DomainConfig, source: str) -> None:
    diffs = play_differences(embedded, against)
    if diffs:
        raise ValueError(
            f"{source} was made with other settings than the installed domain {against.name!r}: "
            + "; ".join(diffs)
            + ". Pass the file's settings on the command line (for example "
            "domain.env_kwargs.KEY=VALUE) if they are what you mean to play"
        )


# ------------------------------------------------------------------ names and paths from files
def run_groups() -> tuple[str, ...]:
    """Every name a run's ``arch`` (its study group) may have: the evolved architectures, the installed
    baselines' names and each architecture trained by an algo whose actor is one (``rppo-cs``, ``ppo-s``)."""
    from cskill.config import ARCH_ALGOS, available, load_algo
    from cskill.networks import ARCHS

    names = list(ARCHS)
    for algo in available("algo"):
        try:
            cfg = load_algo(algo)
        except Exception:  # an installed algo file that does not load names no group
            continue
        if cfg.kind.value in ARCH_ALGOS:
            names += [f"{ARCH_ALGOS[cfg.kind.value]}-{a}" for a in ARCHS]
        else:
            names.append(cfg.name)
    return tuple(dict.fromkeys(names))


def closed_name(value: Any, allowed: tuple[str, ...] | list[str], key: str, source: str) -> str:
    """``value`` when it is one of ``allowed`` (a name read from a file, used to build a path or pick code),
    else a one-line ValueError naming the file and the key."""
    if not isinstance(value, str) or value not in allowed:
        shown = repr(value)[:80]
        hint = " (a domain of your own: name its file, +domain=path/to/NAME.yaml)" if key == "domain.name" else ""
        raise ValueError(f"{source}: {key}={shown} is not one of {', '.join(allowed)}{hint}")
    return value


def symlinks_in(directory: Path, limit: int = 5) -> list[Path]:
    """Up to ``limit`` symlinks inside ``directory`` (not the directory itself), never followed."""
    found: list[Path] = []
    if not Path(directory).is_dir():
        return found
    for root, dirs, files in os.walk(directory, followlinks=False):
        for name in dirs + files:
            p = Path(root) / name
            if p.is_symlink():
                found.append(p)
                if len(found) >= limit:
                    return found
    return found


class SymlinkInRunDir(ValueError):
    """A run or study directory holding a symlink: no writer or collector follows one."""


def refuse_symlinks(directory: Path, what: str = "run directory") -> None:
    """Refuse a directory that holds a symlink (a received run directory could point a writer elsewhere)."""
    links = symlinks_in(directory)
    if links:
        raise SymlinkInRunDir(
            f"{links[0]} is a symlink inside the {what} {directory}; cskill never writes or copies through one. "
            "Replace it by the file itself (or remove it) and run again"
        )
