"""The commands: ``cskill-train`` (``train.py``), ``cskill-study`` (``generalize.py``), ``cskill-baseline``
(``baseline.py``). Each is a Hydra app in its module; :func:`launch` is what every command does first."""

from __future__ import annotations

import dataclasses
import sys
import typing
from collections.abc import Callable
from typing import Any

HELP = ("--help", "-h", "--hydra-help", "--info")


def has_domain(argv: list[str]) -> bool:
    """True when the command line picks a domain (or only asks Hydra for help)."""
    return any(a.lstrip("+~").startswith("domain=") or a in HELP for a in argv)


def no_domain(program: str) -> None:
    """Exit listing the domains and how to pick one."""
    from cskill.config import CONF_DIR, available

    sys.exit(
        f"No domain chosen. Available domains: {', '.join(available('domain', CONF_DIR))}.\n"
        f"Pick one with +domain=NAME, e.g.:  python {program} +domain=fb\n"
        f"Your own domain: +domain=path/to/NAME.yaml (see docs/your-own-domain.md)"
    )


GROUPS = ("domain", "evaluator", "algo")  # config groups chosen by name (``+domain=fb``, ``algo=ppo_stack``)


def _field_types(tp: Any) -> dict[str, Any] | None:
    """A dataclass's fields and their types, or None for a type that is not one."""
    if dataclasses.is_dataclass(tp):
        hints = typing.get_type_hints(tp)
        return {f.name: hints[f.name] for f in dataclasses.fields(tp)}
    return None


def unknown_key(key: str, schema: type) -> str | None:
    """Why a command-line key names no setting of ``schema`` (with the closest known key), or None when it does.
    Keys under a mapping of free names (``domain.env_kwargs.*``, ``domain.parameters.NAME.*``) are accepted."""
    import difflib

    tp, seen = schema, []
    for part in key.split("."):
        fields = _field_types(tp)
        if fields is None:
            origin = typing.get_origin(tp)
            if origin in (dict, typing.Dict) or tp in (dict, typing.Any):  # noqa: UP006
                args = typing.get_args(tp)
                tp = args[1] if len(args) == 2 else typing.Any
                seen.append(part)
                continue
            if origin in (list, typing.List) and part.isdigit():  # noqa: UP006  (an item: domain.stop.0.value)
                args = typing.get_args(tp)
                tp = args[0] if args else typing.Any
                seen.append(part)
                continue
            if origin is typing.Union:
                inner = [a for a in typing.get_args(tp) if a is not type(None)]
                tp = inner[0] if inner else typing.Any
                fields = _field_types(tp)
            if fields is None:
                return None if tp is typing.Any else f"{'.'.join(seen)} is a {getattr(tp, '__name__', tp)}, not a block"
        if part not in fields:
            near = difflib.get_close_matches(part, list(fields), n=1)
            here = ".".join([*seen, near[0]]) if near else None
            return f"no setting {key!r}" + (f"; did you mean {here}?" if here else f"; known here: {sorted(fields)}")
        tp, seen = fields[part], [*seen, part]
    return None


def key_errors(argv: list[str], schema: type) -> list[str]:
    """Each command line key that no setting of ``schema`` has (with or without ``+``), as a one-line message
    naming the closest known one; Hydra's own keys and the config groups are left to Hydra."""
    from cskill.checks import command_line_keys

    errors = []
    for arg in argv:
        if arg.startswith("-") or "=" not in arg and not arg.startswith("~"):
            continue
        for key in sorted(command_line_keys([arg])):
            if key.startswith(("hydra", "+hydra")) or key in GROUPS or "/" in key:
                continue
            why = unknown_key(key, schema)
            if why:
                errors.append(f"{arg}: {why}")
    return errors


def check_keys(argv: list[str], schema: type) -> None:
    """:func:`key_errors`, the first one as the command's one-line exit, before anything is written."""
    errors = key_errors(argv, schema)
    if errors:
        sys.exit(f"error: {errors[0]}")


def resolve_domains(argv: list[str]) -> list[str]:
    """The command line with each ``+domain=path/to/NAME.yaml`` (a domain of the user's, by its file) made a domain
    of this process and chosen as ``+domain=NAME``; raises ``ConfigError`` (one line naming the file or the
    unknown domain)."""
    from cskill.config import ConfigError, available, domain_file

    out = []
    for arg in argv:
        key, sep, value = arg.partition("=")
        if sep and key.lstrip("+~") == "domain" and not any(c in value for c in "()[]{}*"):  # no sweep function
            names = []
            for v in value.split(","):
                names.append(domain_file(v) if v.endswith((".yaml", ".yml")) else v)
                known = available("domain")
                if names[-1] not in known:
                    raise ConfigError(
                        f"{arg}: unknown domain {v!r}; available: {', '.join(known)} "
                        "(or the path of a domain file, +domain=path/to/NAME.yaml)"
                    )
            arg = f"{key}={','.join(names)}"
        out.append(arg)
    return out


def domain_files(argv: list[str]) -> list[str]:
    """:func:`resolve_domains` for a command: a bad file or domain exits with its one line."""
    from cskill.config import ConfigError

    try:
        return resolve_domains(argv)
    except ConfigError as err:
        sys.exit(f"error: {err}")


def launch(main: Callable[[], object], program: str, schema: type | None = None) -> None:
    """A command's start: a domain must be chosen, every key must be a setting, and the run or sweep directory
    must be writable (one line each, before Hydra creates anything); then the Hydra app."""
    from cskill.run import check_output_args

    if not has_domain(sys.argv[1:]):
        no_domain(program)
    sys.argv[1:] = domain_files(sys.argv[1:])
    if schema is not None:
        check_keys(sys.argv[1:], schema)
    check_output_args(sys.argv[1:])
    main()


def resume_hint() -> str:
    """What to run to resume this run: the same command, or for a sweep (its directory holds the launch time)
    the same command with this sweep's directory named."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    if hc.mode is RunMode.MULTIRUN and "hydra.sweep.dir" not in " ".join(hc.overrides.hydra):
        return f"run the same command with hydra.sweep.dir={hc.sweep.dir} to resume this sweep"
    return "run the same command again to resume"
