"""What a file may decide: nothing that runs code. Settings read from a network or agent file are plain data
(never interpolated), and what is played comes from the installed domain files, never from a file."""

from __future__ import annotations

import dataclasses
from typing import Any

from cskill.config import DomainConfig, load_domain, plain, typed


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


def play_differences(embedded: DomainConfig, installed: DomainConfig) -> list[str]:
    """``KEY: file VALUE vs installed VALUE`` for each setting that decides play and differs."""
    a, b = plain(embedded), plain(installed)
    return [f"domain.{k}: file {a.get(k)!r} vs installed {b.get(k)!r}" for k in PLAY_KEYS if a.get(k) != b.get(k)]


def trusted_domain(embedded: DomainConfig, given: DomainConfig | None = None, source: str = "the file") -> DomainConfig:
    """The domain a network or agent file is played in, from the installed domain files, never from the file.

    ``given`` (e.g. the study's ``+domain=NAME`` with its overrides) or else the installed domain of the file's
    name with the file's env kwargs (arguments to the installed env, such as a game variant). Refused, with the
    differences named, when the file's domain differs from it in anything that decides play (``PLAY_KEYS``).
    """
    if given is None:
        given = dataclasses.replace(load_domain(embedded.name), env_kwargs=dict(embedded.env_kwargs))
    if given.name != embedded.name:
        raise ValueError(f"{source} was trained on {embedded.name!r}, not {given.name!r}")
    diffs = play_differences(embedded, given)
    if diffs:
        raise ValueError(
            f"{source} was made with other settings than the installed domain {given.name!r}: "
            + "; ".join(diffs)
            + ". Pass the file's settings on the command line (for example "
            "domain.env_kwargs.KEY=VALUE) if they are what you mean to play"
        )
    return given
