"""The networks a study tests: run directories (or globs) -> final networks with their run summaries."""

from __future__ import annotations

import dataclasses
import glob
import os
import re
from collections.abc import Sequence
from pathlib import Path

from cskill.network_file import Network, read_final, run_files
from cskill.summary import RunSummary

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


def rule_met(net: Network) -> bool:
    """Did the network's run meet its stopping rule (from its final/summary.json)?"""
    return net.summary is not None and net.summary.rule_met


def is_agent(net) -> bool:
    """A gradient-RL baseline agent (no genome, no Context/Skill modules) rather than an evolved network."""
    return net.kind == "baseline"


def finished(net) -> bool:
    """An evolved run is finished when it met its stopping rule, or, with its rule off (``stop_early=false``),
    when it has run its budget; a baseline run when it has trained to its end (its budget, or the rule): what
    it learned in that budget is its result either way."""
    if is_agent(net):
        return net.summary is not None
    return rule_met(net) or (net.summary is not None and net.summary.stop_early is False)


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
        summary = RunSummary.read(run_files(run)[1])
        if summary is not None and summary.stop_early is None:  # a summary without it: the run's config.yaml's
            summary = dataclasses.replace(summary, stop_early=_stop_early(Path(run)))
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
