"""One run summary for both kinds of run (cskill.summary), and one run skeleton for both trainers (cskill.run)."""

from __future__ import annotations

import dataclasses
import inspect
import json
import re
from pathlib import Path

import pytest

from cskill.baseline.trainer import BaselineTrainer
from cskill.run import RunSkeleton
from cskill.summary import BASELINE, EVOLUTION, RunSummary
from cskill.trainer import Trainer
from tests.helpers import run_summary

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = sorted((ROOT / "results").glob("**/summary.json"))


def test_every_committed_summary_reads_and_writes_back_its_own_fields():
    """Each results/*/summary.json is a RunSummary: its kind is the kind of network beside it (agent.pt for a
    baseline, network.pt for an evolved run), and writing it back keeps every field of the file, value for
    value."""
    assert len(COMMITTED) > 200
    kinds = {EVOLUTION: 0, BASELINE: 0}
    for path in COMMITTED:
        s = RunSummary.read(path)
        kinds[s.kind] += 1
        assert s.kind == (BASELINE if (path.parent / "agent.pt").exists() else EVOLUTION), path
        assert (path.parent / ("agent.pt" if s.is_baseline else "network.pt")).exists(), path
        raw, back = json.loads(path.read_text()), s.to_dict()
        assert {k: back[k] for k in raw} == raw, path
        assert back["rule_met_at_unit"] == ("env steps" if s.is_baseline else "generation")
    assert kinds[EVOLUTION] > 100 and kinds[BASELINE] > 50


def test_what_a_summary_says_of_its_run():
    ev = run_summary("cs", 2, True, generations=2500, rule_met_at=312)
    assert (ev.budget, ev.rule, ev.trained) == ("2500 generations", "met at generation 312", 2500)
    base = run_summary("ppo_stack", 1, False, kind=BASELINE, timesteps=3_000_000, algo="ppo")
    assert (base.budget, base.rule) == ("3,000,000 env steps", "not met in 3,000,000 env steps")
    # a baseline's cost counts its rule checks (its eval steps less the validation's), never its validation
    cost = dataclasses.replace(
        base,
        env_steps=1000,
        wall_time_s=10.0,
        eval_env_steps=700,
        check_seconds=2.5,
        validation={"env_steps": 200, "scores": {"hits": {"mean": 1.5}}},
    )
    assert cost.training_cost() == (1500, 12.5) and cost.validation_mean("hits") == 1.5
    assert cost.validation_mean("pipes") is None
    assert dataclasses.replace(ev, env_steps=9, wall_time_s=3.0).training_cost() == (9, 3.0)
    # a kind's own fields are left out of the other kind's file
    assert "timesteps" not in ev.to_dict() and "generations" not in base.to_dict()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"rule_met": "false"}, 'rule_met="false" must be bool'),
        ({"seed": True}, "seed=true must be int"),
        ({"wall_time_s": None}, "wall_time_s=null must be int or float"),
        ({"rule_met": False}, "rule_met=False does not agree with rule_met_at"),
        ({"kind": "tabular"}, "kind='tabular' must be 'evolution' or 'baseline'"),
        ({"final": None}, "final=null must be dict"),
    ],
)
def test_a_received_summary_is_refused_field_by_field(tmp_path, edit, message):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({**run_summary().to_dict(), **edit}))
    with pytest.raises(ValueError, match=f"^{path}: {message}"):
        RunSummary.read(path)
    data = run_summary().to_dict()
    del data["env_steps"]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="env_steps is missing: not a run summary"):
        RunSummary.read(path)
    link = tmp_path / "link.json"
    link.symlink_to(path)
    with pytest.raises(ValueError, match="is a symbolic link"):
        RunSummary.read(link)
    assert RunSummary.read(tmp_path / "none.json") is None


def test_both_trainers_live_in_one_skeleton():
    """The lock, the resume banner, the rounds with their signals, progress and interruption, and the final
    summary are the skeleton's; neither trainer has its own run() or loop."""
    for trainer in (Trainer, BaselineTrainer):
        assert issubclass(trainer, RunSkeleton)
        for name in ("run", "_rounds", "_remove_stale_temp_files"):
            assert getattr(trainer, name) is getattr(RunSkeleton, name), (trainer.__name__, name)
        for hook in ("_read_checkpoint", "_resuming", "_start", "_done", "_round", "_save_due", "_save", "_keep"):
            assert getattr(trainer, hook) is not getattr(RunSkeleton, hook, None), (trainer.__name__, hook)
        src = inspect.getsource(trainer)
        assert not re.search(r"^\s*while\b", src, re.M)  # no loop of rounds of its own
        assert "interruptible" not in src and "RunLock" not in src
        assert "summary.json" not in src  # written by the skeleton, once, from the typed record
