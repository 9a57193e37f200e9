"""The one summary every training run writes (``final/summary.json``), as a typed record.

Both kinds of run write it: an evolved run (``kind: evolution``, its budget in generations) and a gradient-RL
baseline (``kind: baseline``, its budget in env steps). The fields both have come first; each kind's own are
``None`` for the other kind and left out of its file. :meth:`RunSummary.read` type-checks every field it reads
(a received file is data); the study, the tools and the commands read runs only through it.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

EVOLUTION, BASELINE = "evolution", "baseline"
UNITS = {EVOLUTION: "generation", BASELINE: "env steps"}  # what ``rule_met_at`` counts, per kind


@dataclass(frozen=True)
class RunSummary:
    """One finished run: what it was, whether it met its stopping rule and when, its final scores, its
    validation on fresh episodes, and what it cost."""

    kind: str  # "evolution" or "baseline"
    domain: str
    arch: str  # an architecture (cs, c, s), or a baseline's algo name
    seed: int
    protocol: str  # "paper" or "fair" for an evolved run, "baseline" for a baseline
    rule_met: bool
    rule_met_at: int | None  # the generation, or the env step, at which the rule was first met
    stopped_by_rule: bool
    final: dict[str, float]  # the final network's (agent's) scores, per objective
    final_scores_are: str
    validation: dict[str, Any] | None  # run.validate()'s record, on fresh training-range episodes
    wall_time_s: float
    env_steps: int  # the env steps it trained on (an evolved run: every individual of every generation)
    stop_early: bool | None = None  # False: the rule was off, its result is its budget's; None: not recorded
    n_params: int | None = None
    code: dict[str, Any] = field(default_factory=dict)  # the package version and commit that ran it
    # an evolved run's own
    generations: int | None = None
    sampling: str | None = None
    operators: dict[str, Any] | None = None  # the SBX and mutation settings the run's optimizer held
    final_is_safe: bool | None = None
    final_chosen_by: str | None = None
    rule_recheck: dict[str, Any] | None = None  # the rule-meeting individual on fresh sets of training episodes
    # a baseline's own
    algo: str | None = None
    timesteps: int | None = None
    check_seconds: float | None = None
    eval_env_steps: int | None = None  # its rule checks' and its validation's env steps
    algo_config: dict[str, Any] | None = None

    def __post_init__(self):
        if self.kind not in UNITS:
            raise ValueError(f"kind={self.kind!r} must be {EVOLUTION!r} or {BASELINE!r}")

    # ------------------------------------------------------------------ reading off it
    @property
    def is_baseline(self) -> bool:
        return self.kind == BASELINE

    @property
    def rule_met_at_unit(self) -> str:
        return UNITS[self.kind]

    @property
    def trained(self) -> int:
        """How far it trained: generations for an evolved run, env steps for a baseline."""
        return int((self.timesteps if self.is_baseline else self.generations) or 0)

    @property
    def budget(self) -> str:
        """``2500 generations`` or ``3,000,000 env steps``: how far it trained, in its kind's unit."""
        return f"{self.trained:,} env steps" if self.is_baseline else f"{self.trained} generations"

    @property
    def rule(self) -> str:
        """``met at generation 312``, ``met at env step 585,728`` or ``not met in 2500 generations``."""
        if not self.rule_met:
            return f"not met in {self.budget}"
        return f"met at env step {self.rule_met_at:,}" if self.is_baseline else f"met at generation {self.rule_met_at}"

    def training_cost(self) -> tuple[int, float]:
        """(env steps, wall seconds) it spent to be trained and stopped. An evolved run: all individuals of all
        generations (its stopping rule reads those episodes). A baseline: its SB3 steps plus its rule checks'
        (``eval_env_steps`` less the validation's, ``check_seconds``), extra episodes it played only to decide
        when to stop. Validation is counted for neither."""
        steps, seconds = int(self.env_steps), float(self.wall_time_s)
        if self.is_baseline:
            steps += int(self.eval_env_steps or 0) - int((self.validation or {}).get("env_steps", 0))
            seconds += float(self.check_seconds or 0.0)
        return steps, seconds

    def validation_mean(self, name: str) -> float | None:
        """The validation mean of objective or metric ``name``, or None when not recorded."""
        score = ((self.validation or {}).get("scores") or {}).get(name)
        return float(score["mean"]) if isinstance(score, dict) and "mean" in score else None

    # ------------------------------------------------------------------ the file
    def to_dict(self) -> dict[str, Any]:
        """The file's fields: every field of both kinds that is set (the other kind's are left out), and
        ``rule_met_at_unit`` for a reader that does not know the kinds."""
        other = OWN[BASELINE if self.kind == EVOLUTION else EVOLUTION]
        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in other and not (f.name == "stop_early" and self.stop_early is None)
        }
        out["rule_met_at_unit"] = self.rule_met_at_unit
        return out

    def write(self, path: Path) -> None:
        """``path`` (``final/summary.json``), written atomically."""
        from cskill.checkpoint import write_text_atomic

        write_text_atomic(Path(path), json.dumps(self.to_dict(), indent=2), what="run summary")

    @classmethod
    def from_dict(cls, data: Any, source: str = "run summary") -> RunSummary:
        """A summary from its file's mapping, every field type-checked (a one-line ValueError names ``source``
        and the field). The fields it does not know are ignored. A file without ``kind`` is a baseline's when it
        names its ``algo``, an evolved run's otherwise."""
        if not isinstance(data, dict):
            raise ValueError(f"{source} is not a run summary: a JSON object is expected, not a {type(data).__name__}")
        data = dict(data)
        data.setdefault("kind", BASELINE if "algo" in data else EVOLUTION)
        values = {}
        for f in dataclasses.fields(cls):
            if f.name not in data:
                continue
            v, kinds = data[f.name], TYPES[f.name]
            ok = isinstance(v, kinds) and not (isinstance(v, bool) and bool not in kinds)
            if ok and isinstance(v, float) and not math.isfinite(v):
                ok = False
            if not ok:
                want = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
                raise ValueError(f"{source}: {f.name}={json.dumps(v)[:60]} must be {want}")
            values[f.name] = float(v) if float in kinds and int in kinds and v is not None else v
        for key in REQUIRED:
            if key not in values:
                raise ValueError(f"{source}: {key} is missing: not a run summary")
        if values["rule_met"] != (values["rule_met_at"] is not None):
            raise ValueError(f"{source}: rule_met={values['rule_met']} does not agree with rule_met_at")
        try:
            return cls(**values)
        except ValueError as err:  # what the record itself refuses (its kind)
            raise ValueError(f"{source}: {err}") from None

    @classmethod
    def read(cls, path: Path) -> RunSummary | None:
        """The summary in ``path``, or None when there is none; a one-line ValueError names the file and what is
        wrong (a list, a directory, a 100,000-deep nesting or ``"rule_met": "false"`` is refused)."""
        path = Path(path)
        if not path.exists() and not path.is_symlink():
            return None
        if path.is_symlink():
            raise ValueError(f"{path} is a symbolic link, not a file of the run")
        if not path.is_file():
            raise ValueError(f"{path} is not a file")
        try:
            data = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError, RecursionError) as err:
            raise ValueError(f"{path} is not a readable run summary ({type(err).__name__})") from None
        return cls.from_dict(data, str(path))


_INT, _NUM, _STR, _NONE = (int,), (int, float), (str,), (type(None),)
TYPES: dict[str, tuple[type, ...]] = {  # the types each field's value must have in a file
    "kind": _STR,
    "domain": _STR,
    "arch": _STR,
    "seed": _INT,
    "protocol": _STR,
    "rule_met": (bool,),
    "rule_met_at": _INT + _NONE,
    "stopped_by_rule": (bool,),
    "stop_early": (bool,) + _NONE,
    "final": (dict,),
    "final_scores_are": _STR,
    "validation": (dict,) + _NONE,
    "wall_time_s": _NUM,
    "env_steps": _INT,
    "n_params": _INT + _NONE,
    "code": (dict,),
    "generations": _INT + _NONE,
    "sampling": _STR + _NONE,
    "operators": (dict,) + _NONE,
    "final_is_safe": (bool,) + _NONE,
    "final_chosen_by": _STR + _NONE,
    "rule_recheck": (dict,) + _NONE,
    "algo": _STR + _NONE,
    "timesteps": _INT + _NONE,
    "check_seconds": _NUM + _NONE,
    "eval_env_steps": _INT + _NONE,
    "algo_config": (dict,) + _NONE,
}
OWN = {  # each kind's own fields
    EVOLUTION: ("generations", "sampling", "operators", "final_is_safe", "final_chosen_by", "rule_recheck"),
    BASELINE: ("algo", "timesteps", "check_seconds", "eval_env_steps", "algo_config"),
}
REQUIRED = tuple(  # every field without a default, the kind excepted (see from_dict)
    f.name
    for f in dataclasses.fields(RunSummary)
    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
)[1:]
