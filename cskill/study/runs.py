"""The networks a study tests: run directories (or globs) -> final networks with their run summaries."""

from __future__ import annotations

import glob
import json
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

from cskill.network_file import Network, read_final, run_files

UNFINISHED = "-unfinished"  # suffix of the group of networks whose run did not meet the stopping rule it applied


def find_runs(patterns: Sequence[str | Path]) -> list[str]:
    """Run directories from paths or glob patterns (keeping the finished runs a pattern matches), each once.

    A path is taken literally when it exists (a directory may be named ``run[1]``); only a path that does not
    exist is read as a glob pattern, and then it says so when nothing matches."""
    out: list[str] = []
    seen: set[str] = set()  # resolved paths: one run once, however it is spelled (``x``, ``x/``, ``./x``)
    for p in map(str, patterns):
        if glob.has_magic(p) and not Path(p).exists():
            hits = [h for h in sorted(glob.glob(p)) if run_files(h)[0].exists()]
            if not hits:
                raise FileNotFoundError(
                    f"{p!r} is no existing path, and read as a glob pattern it matches no "
                    "finished run (with final/network.pt or final/agent.pt)"
                )
        else:
            hits = [p]
        for h in hits:
            if os.path.realpath(h) not in seen:
                seen.add(os.path.realpath(h))
                out.append(h)
    return out


# the fields of a run's summary.json a study reads, and the types each must have (a received file is data)
_INT = (int,)
SUMMARY_TYPES: dict[str, tuple[type, ...]] = {
    "domain": (str,),
    "arch": (str,),
    "seed": _INT,
    "rule_met": (bool,),
    "rule_met_at": (int, type(None)),
    "stopped_by_rule": (bool,),
    "stop_early": (bool,),
    "generations": _INT,
    "timesteps": _INT,
    "env_steps": _INT,
    "eval_env_steps": _INT,
    "wall_time_s": (int, float),
    "check_seconds": (int, float),
    "final": (dict,),
    "validation": (dict,),
    "rule_recheck": (dict, type(None)),
}


def read_summary(path: Path) -> dict:
    """A run's summary.json, every field a study reads type-checked; a one-line ValueError names the file and
    the field (a list, a directory, a 100,000-deep nesting or ``"rule_met": "false"`` is refused)."""
    path = Path(path)
    if not path.exists():
        return {}
    if not path.is_file():
        raise ValueError(f"{path} is not a file")
    try:
        data = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError, RecursionError) as err:
        raise ValueError(f"{path} is not a readable run summary ({type(err).__name__})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a run summary: a JSON object is expected, not a {type(data).__name__}")
    for key, kinds in SUMMARY_TYPES.items():
        if key not in data:
            continue
        v = data[key]
        ok = isinstance(v, kinds) and not (isinstance(v, bool) and bool not in kinds)
        if ok and isinstance(v, float) and not math.isfinite(v):
            ok = False
        if not ok:
            want = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
            raise ValueError(f"{path}: {key}={json.dumps(v)[:60]} must be {want}")
    return data


def rule_met(net: Network) -> bool:
    """Did the network's run meet its stopping rule (from its final/summary.json)?"""
    return bool(net.summary.get("rule_met", False))


def is_agent(net) -> bool:
    """A gradient-RL baseline agent (no genome, no Context/Skill modules) rather than an evolved network."""
    return net.kind == "baseline"


def finished(net) -> bool:
    """An evolved run is finished when it met its stopping rule, or, with its rule off (``stop_early=false``),
    when it has run its budget; a baseline run when it has trained to its end (its budget, or the rule): what
    it learned in that budget is its result either way."""
    if is_agent(net):
        return bool(net.summary)
    return rule_met(net) or net.summary.get("stop_early") is False


def training_cost(summary: dict) -> tuple[int, float] | None:
    """(env steps, wall seconds) a run spent to be trained and stopped, from its summary.json, or None when it
    records neither. An evolved run: all individuals of all generations (its stopping rule reads those
    episodes). A baseline: its SB3 steps plus its rule checks' (``eval_env_steps`` less the validation's,
    ``check_seconds``), which are extra episodes it played only to decide when to stop. Validation is
    counted for neither."""
    if "env_steps" not in summary or "wall_time_s" not in summary:
        return None
    steps, seconds = int(summary["env_steps"]), float(summary["wall_time_s"])
    if "eval_env_steps" in summary:  # a baseline
        steps += int(summary["eval_env_steps"]) - int(summary.get("validation", {}).get("env_steps", 0))
        seconds += float(summary.get("check_seconds", 0.0))
    return steps, seconds


def family(net) -> str:
    """A network's architecture, with the ablation its run was trained under (``cs``, ``cs@public``)."""
    ablation = getattr(net, "ablation", "")
    return f"{net.arch}@{ablation}" if ablation else net.arch


def group(net: Network) -> str:
    """The group a network is reported in: its architecture (``ARCH@ABLATION`` for a run of an ablation), with
    ``-unfinished`` if its run is not :func:`finished` (an evolved run that did not meet its stopping rule)."""
    return family(net) if finished(net) else family(net) + UNFINISHED


ABLATION_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def load_ablations(ablations: dict, include_unfinished: bool = False) -> list[Network]:
    """The networks of each ablation's runs (``{name: [DIR or glob, ...]}``), each marked with its name: their
    groups are ``ARCH@NAME``, beside the paper protocol's ``ARCH``."""
    if ablations and not isinstance(ablations, dict):
        raise ValueError(
            f"ablations= takes {{NAME: DIRS}}, e.g. ablations='{{fair: \"runs/fair/*\"}}', not {ablations!r}"
        )
    nets = []
    for name, patterns in (ablations or {}).items():
        if not ABLATION_NAME.match(str(name)):
            raise ValueError(
                f"ablation name {name!r}: use lower-case letters, digits and '_' (it becomes the group ARCH@{name})"
            )
        patterns = patterns if isinstance(patterns, (list, tuple)) else [patterns]
        for net in load_networks(patterns, include_unfinished):
            net.ablation = str(name)
            nets.append(net)
    return nets


def _stop_early(run: Path) -> bool:
    """Whether the run's config applied its stopping rule (config.yaml's ``stop_early``; True when unknown)."""
    import yaml

    for path in (run / "config.yaml", run / ".hydra" / "config.yaml"):
        if path.exists():
            try:
                return (yaml.safe_load(path.read_text()) or {}).get("stop_early", True) is not False
            except (yaml.YAMLError, RecursionError, AttributeError):  # not a mapping, or too deep to read
                return True
    return True


def load_networks(patterns: Sequence[str | Path], include_unfinished: bool = False) -> list[Network]:
    """The final network (or baseline agent) of each run; runs whose stopping rule was not met are refused
    unless asked for."""
    nets = []
    for run in find_runs(patterns):
        summary = read_summary(run_files(run)[1])
        if summary and "stop_early" not in summary:  # older summaries: their run's config.yaml says it
            summary["stop_early"] = _stop_early(Path(run))
        nets.append(read_final(run, summary))
    seen: dict[tuple[str, int], str] = {}
    for n in nets:
        other = seen.setdefault((family(n), n.seed), n.run)
        if other != n.run:
            raise ValueError(
                f"{other} and {n.run} are both {family(n)} seed {n.seed}: a study counts one run per architecture "
                "and seed (pass a run of another protocol under ablations=)"
            )
    names = {n.domain.name for n in nets}
    if len(names) > 1:
        raise ValueError(f"the runs come from different domains {sorted(names)}; study one domain at a time")
    unfinished = [n.run for n in nets if not finished(n)]
    if unfinished and not include_unfinished:
        raise ValueError(
            f"{len(unfinished)} run(s) did not meet their stopping rule: {', '.join(unfinished)}. "
            "The study uses finished runs only; pass include_unfinished=true to study them too "
            "(they are then reported as their own groups, never pooled with finished ones)"
        )
    return nets
