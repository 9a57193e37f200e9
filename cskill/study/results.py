"""A study's results (its ``stats.json``) as typed records, for the tools and readers that render them.

:meth:`StudyResults.read` reads a study directory's ``stats.json`` once and gives its parts by name: the groups'
per-seed statistics and the seed-level tests of the primary analysis (the runs that met their rule) and of
the secondary one (all runs), the claim's tables with their families, and the paper's one-network view.
A field a study did not compute is ``None``; a file that is not a study's results raises a one-line
ValueError naming it.
"""

from __future__ import annotations

import dataclasses
import json
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


def _build(cls, data: Any, where: str):
    """``cls`` from a mapping: its known fields, each checked against its annotation (a received file is data;
    a one-line ValueError names ``where`` and the field), the rest ignored."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: a mapping is expected, not a {type(data).__name__}")
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        v, kind = data[f.name], str(f.type)
        if v is None and "None" in kind:
            values[f.name] = v
            continue
        base = kind.split("[")[0].split(" | ")[0]
        ok = {
            "float": isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)),
            "int": isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)),
            "bool": isinstance(v, (bool, np.bool_)),
            "str": isinstance(v, str),
            "dict": isinstance(v, dict),
            "list": isinstance(v, list),
        }.get(base, True)
        if not ok:
            raise ValueError(f"{where}: {f.name}={json.dumps(v, default=str)[:60]} must be {kind}")
        values[f.name] = v
    missing = [
        f.name
        for f in dataclasses.fields(cls)
        if f.name not in values and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ValueError(f"{where}: {', '.join(missing)} missing")
    return cls(**values)


@dataclass(frozen=True)
class GroupStats:
    """One group's statistics on one objective, over its seeds (each seed's mean per test episode)."""

    mean: float
    per_seed: dict[str, float]  # seed -> that run's mean per test episode
    std: float | None = None
    ci95: list[float] | None = None
    median_of_medians: float | None = None
    per_seed_median: dict[str, float] | None = None

    @property
    def seeds(self) -> int:
        return len(self.per_seed)

    def values(self) -> list[float]:
        return list(self.per_seed.values())


@dataclass(frozen=True)
class SeedTest:
    """A seed-level test of two groups on one objective: the difference of their per-seed means (first minus
    second), its 95 % interval and the two-sided permutation p (``None`` when a group has one seed)."""

    mean_diff: float | None = None
    ci95: list[float | None] | None = None
    perm_p: float | None = None
    n_first: int | None = None
    n_second: int | None = None
    hedges_g: float | None = None
    prob_first_better: float | None = None
    perm_exact: bool | None = None
    mw_U: float | None = None
    mw_p: float | None = None
    first_better: bool | None = None

    @property
    def interval(self) -> tuple[float | None, float | None]:
        return tuple(self.ci95) if self.ci95 else (None, None)


@dataclass(frozen=True)
class ClaimRow:
    """One row of the claim's table: CS against another group on one objective, with its verdict, its test,
    the family's corrected p and the largest advantage of CS the data leave standing."""

    pair: str
    objective: str
    sense: str  # "min" or "max"
    verdict: str
    seeds: list[int]
    mean_diff: float | None = None
    ci95: list[float] | None = None
    perm_p: float | None = None
    holm_p: float | None = None
    bh_q: float | None = None
    hedges_g: float | None = None
    prob_first_better: float | None = None
    pooled_sd: float | None = None
    detectable_80: float | None = None
    perm_p_abs: float | None = None
    advantage: float | None = None
    advantage_bound95: float | None = None
    bound_share: float | None = None

    @property
    def testable(self) -> bool:
        return self.verdict != "not testable" and self.mean_diff is not None

    @property
    def bound_text(self) -> str:
        """``80.5 (50 %)``: CS's largest compatible advantage and its share of the other's mean, or ``n/a``."""
        if self.advantage_bound95 is None:
            return "n/a"
        share = f" ({100 * self.bound_share:.0f} %)" if self.bound_share is not None else ""
        return f"{self.advantage_bound95:.3g}{share}"

    @property
    def detectable_text(self) -> str:
        """The smallest difference the test detects at 80 % power, or why there is none."""
        if self.detectable_80 is not None:
            return f"{self.detectable_80:.2f}"
        return "none (no p below 0.05 with so few seeds)" if self.pooled_sd is not None else "n/a"


@dataclass(frozen=True)
class Claim:
    """The claim's table of one analysis: its rows and the size of the family its p are corrected in."""

    what: str = ""
    rows: list[ClaimRow] = field(default_factory=list)
    tests: int | None = None
    family: str | None = None


@dataclass(frozen=True)
class Analysis:
    """The groups of one analysis, their seed-level tests (``seed_tests["cs-c"]["hits"]``) and the paper's
    one-network view of them (``pairs``, ``chosen``; descriptive), when the study made it."""

    groups: dict[str, dict[str, GroupStats]]
    seed_tests: dict[str, dict[str, SeedTest]]
    paper_view: dict[str, Any] | None = None


@dataclass(frozen=True)
class StudyResults:
    """A study's ``stats.json``, by name."""

    path: Path
    domain: str
    primary: Analysis  # the runs that met their stopping rule (the paper's grouping)
    secondary: Analysis | None  # all runs of each architecture, rule met or not (None: the study has no such runs)
    claim: dict[str, Claim]  # per analysis: primary, all_runs, feasible, feasible_all_runs
    by_distance: dict[str, Any] = field(default_factory=dict)  # scores per shell outside the training ranges
    behaviour: dict[str, Any] = field(default_factory=dict)
    references: dict[str, Any] = field(default_factory=dict)  # the reference controllers on the same episodes
    episode_tests: dict[str, Any] = field(default_factory=dict)  # per-episode comparisons of same-seed networks
    episodes_per_network: int | None = None
    total_seconds: float | None = None
    protocols: list[str] = field(default_factory=list)

    @property
    def paper_view(self) -> dict[str, Any]:
        return self.primary.paper_view or {}

    @property
    def all_runs(self) -> Analysis:
        """The secondary analysis when the study has one, else the primary (every run met its rule)."""
        return self.secondary or self.primary

    @property
    def claimed_objectives(self) -> set[str]:
        return {r.objective for c in self.claim.values() for r in c.rows}

    def safe_share(self, group: str) -> float | None:
        """The share of the group's test episodes that meet the safety rule on their own (all distances)."""
        g = (self.by_distance.get("groups") or {}).get(group) or {}
        share = ((g.get("safe_share") or {}).get("all") or {}).get("mean")
        return None if share is None else float(share)

    @classmethod
    def read(cls, study: str | Path) -> StudyResults:
        """``study``'s results: a study directory, or its ``stats.json``."""
        path = Path(study)
        path = path / "stats.json" if path.is_dir() else path
        try:
            st = json.loads(path.read_text())
        except (OSError, ValueError, UnicodeDecodeError, RecursionError) as err:
            raise ValueError(f"{path} is not a readable study result ({type(err).__name__})") from None
        return cls.from_dict(st, path)

    @classmethod
    def from_dict(cls, st: Any, path: str | Path = "stats") -> StudyResults:
        """The results from a study's stats mapping (as :func:`cskill.study.pipeline.run` builds it, or as its
        ``stats.json`` holds it); ``path`` names it in messages."""
        path = Path(path)
        where = str(path)
        if not isinstance(st, dict):
            raise ValueError(f"{path} is not a study's results (a mapping is expected)")
        try:
            secondary = st.get("all_runs")
            return cls(
                path=path,
                domain=str(st["domain"]),
                primary=_analysis(st, where),
                secondary=_analysis(secondary, where + ": all_runs") if secondary and "groups" in secondary else None,
                claim={name: _claim(c, f"{where}: claim.{name}") for name, c in (st.get("claim") or {}).items()},
                by_distance=st.get("by_distance") or {},
                behaviour=st.get("behaviour") or {},
                references=st.get("references") or {},
                episode_tests=st.get("episode_tests") or {},
                episodes_per_network=st.get("episodes_per_network"),
                total_seconds=st.get("total_seconds"),
                protocols=list(st.get("protocols") or []),
            )
        except (KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"{path} is not a study's results ({type(err).__name__}: {err})") from None


def _claim(c: Any, where: str) -> Claim:
    claim = _build(Claim, c, where)
    if not isinstance(claim.rows, list):
        raise ValueError(f"{where}: rows must be a list")
    return dataclasses.replace(
        claim, rows=[_build(ClaimRow, r, f"{where}.rows[{i}]") for i, r in enumerate(claim.rows)]
    )


def _analysis(st: dict, where: str) -> Analysis:
    return Analysis(
        {
            g: {ob: _build(GroupStats, s, f"{where}: groups.{g}.{ob}") for ob, s in per.items()}
            for g, per in st["groups"].items()
        },
        {
            pair: {ob: _build(SeedTest, t, f"{where}: seed_tests.{pair}.{ob}") for ob, t in per.items()}
            for pair, per in (st.get("seed_tests") or {}).items()
        },
        st.get("paper_view"),
    )
