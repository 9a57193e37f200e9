"""Which settings may change on resume, read off the schema's marks: the same keys as the rule it replaced."""

from __future__ import annotations

import pytest

from cskill.baseline.trainer import is_free as baseline_free
from cskill.config import BaselineConfig, TrainConfig, available, free_on_resume, load_algo, load_domain, plain
from cskill.run import flatten
from cskill.trainer import is_free as train_free


def _study_only(key: str) -> bool:  # the hand-written rule the marks replaced, as it was
    return (
        key in ("domain.action_labels", "domain.general_episodes", "domain.reference_grid_steps", "domain.feasible")
        or key.startswith(("domain.behaviour.", "domain.metrics", "domain.study_variants", "domain.references"))
        or key.endswith((".general", ".grid_steps"))
    )


OLD_TRAIN = {
    "evolution.generations",
    "workers",
    "evaluator.kind",
    "evaluator.address",
    "evaluator.num_actors",
    "evaluator.cpus_per_actor",
    "evaluator.compiled_loop",
    "stop_early",
    "validation_episodes",
}
OLD_BASELINE = {"total_timesteps", "check_every", "stop_early", "checkpoint_every", "validation_episodes", "progress"}


def old_train(key: str) -> bool:
    return key in OLD_TRAIN or key.startswith(("log.", "domain.baseline")) or _study_only(key)


def old_baseline(key: str) -> bool:
    return key in OLD_BASELINE or key.startswith("domain.evolution") or _study_only(key)


def _keys(cfg) -> set[str]:
    keys = set(flatten(plain(cfg)))
    # a domain's own blocks, filled as a domain file may fill them
    return keys | {"domain.evolution.population", "domain.baseline.gamma", "domain.behaviour.task.alpha"}


@pytest.mark.parametrize("name", available("domain"))
def test_train_marks_free_the_keys_the_old_rule_did(name):
    keys = _keys(TrainConfig(domain=load_domain(name)))
    changed = {k for k in keys if train_free(k) != old_train(k)}
    assert changed == {"evaluator.recycle_after"}  # now free: replacing workers changes no result (tested)
    assert train_free("evolution.generations") and train_free("log.checkpoint_every") and train_free("workers")
    assert not train_free("evolution.population") and not train_free("seed") and not train_free("domain.evolution")
    assert not train_free("domain.evolution.population") and train_free("domain.baseline.gamma")
    assert train_free(f"domain.parameters.{next(iter(load_domain(name).parameters))}.general")
    assert not train_free(f"domain.parameters.{next(iter(load_domain(name).parameters))}.train")


@pytest.mark.parametrize("name", available("domain"))
def test_baseline_marks_free_the_keys_the_old_rule_did(name):
    keys = _keys(BaselineConfig(domain=load_domain(name), algo=load_algo("ppo_stack")))
    assert {k for k in keys if baseline_free(k) != old_baseline(k)} == set()
    assert baseline_free("domain.evolution.population") and not baseline_free("domain.baseline.gamma")
    assert not baseline_free("algo.learning_rate") and not baseline_free("n_envs")


def test_unknown_keys_are_not_free():
    for key in ("nonsense", "evolution.nonsense", "domain.parameters", "seed.x"):
        assert not free_on_resume(TrainConfig, "train", key)
    assert free_on_resume(TrainConfig, "train", "log")  # a whole block marked free
