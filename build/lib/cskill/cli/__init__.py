"""The commands: ``cskill-train`` (``train.py``), ``cskill-study`` (``generalize.py``), ``cskill-baseline``
(``baseline.py``). Each is a Hydra app in its module; :func:`launch` is what every command does first."""

from __future__ import annotations

import sys
from collections.abc import Callable

HELP = ("--help", "-h", "--hydra-help", "--info")


def has_domain(argv: list[str]) -> bool:
    """True when the command line picks a domain (or only asks Hydra for help)."""
    return any(a.lstrip("+~").startswith("domain=") or a in HELP for a in argv)


def no_domain(program: str) -> None:
    """Exit listing the domains and how to pick one."""
    from cskill.config import CONF_DIR, available

    sys.exit(
        f"No domain chosen. Available domains: {', '.join(available('domain', CONF_DIR))}.\n"
        f"Pick one with +domain=NAME, e.g.:  python {program} +domain=fb"
    )


def launch(main: Callable[[], object], program: str) -> None:
    """A training command's start: a domain must be chosen, and the run or sweep directory must be writable
    (one line each, before Hydra creates anything); then the Hydra app."""
    from cskill.run import check_output_args

    if not has_domain(sys.argv[1:]):
        no_domain(program)
    check_output_args(sys.argv[1:])
    main()
