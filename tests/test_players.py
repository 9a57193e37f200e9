"""One player abstraction for evolved networks and trained agents (cskill.evaluation.PlayerSpec)."""

from __future__ import annotations

import ast
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.baseline.agent_file import AgentSpec
from cskill.evaluation import Genomes, LocalEvaluator, rollout
from cskill.network_file import policy_from_run, read_network, save_network
from cskill.networks import count_params, genome_to_module

ROOT = Path(__file__).resolve().parent.parent


def test_the_engine_is_given_players_never_a_dummy_genome():
    """No module of the package passes the engine an empty (1, 0) genome array beside an agent any more."""
    for path in (ROOT / "cskill").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and ast.unparse(node.func).endswith("zeros") and node.args:
                assert ast.unparse(node.args[0]) != "(1, 0)", f"{path}: {ast.unparse(node)}"


def test_genomes_cut_into_jobs_as_the_evaluators_cut_them(fb_domain):
    g = np.random.default_rng(0).normal(size=(5, count_params("s", 6, 2))).astype(np.float32)
    players = Genomes("s", g)
    assert len(players) == 5 and np.array_equal(players.part(slice(1, 3)).genomes, g[1:3])
    tasks = fb_domain.training_tasks(np.random.default_rng(1)).select(0, 2)
    whole = LocalEvaluator(fb_domain).evaluate(players, tasks)
    alone = rollout(fb_domain, Genomes("s", g[3:4]), tasks)
    rows = whole["individual"] == 3
    assert np.array_equal(whole["f0"][rows], alone["f0"]) and np.array_equal(whole["f1"][rows], alone["f1"])
    with pytest.raises(ValueError, match="one row per individual"):
        Genomes("s", g[0])


def test_an_agent_is_one_individual():
    spec = AgentSpec("ppo/seed0", {}, {})
    assert len(spec) == 1 and spec.part(slice(0, 1)) is spec
    with pytest.raises(ValueError, match="an agent plays as one individual"):
        spec.part(slice(0, 2))


def test_a_network_read_from_its_file_plays_as_its_module_does(tmp_path, fb_domain):
    """``policy_from_run`` (the recorder's policy) plays through the engine's player; its actions are those of
    the plain ``nn.Module`` with the domain's action map, step by step over an episode."""
    n = count_params("cs", fb_domain.n_obs, fb_domain.n_act)
    genome = np.random.default_rng(3).normal(0, 1, n).astype(np.float32)
    path = tmp_path / "final" / "network.pt"
    path.parent.mkdir()
    save_network(path, genome, "cs", fb_domain.n_obs, fb_domain.n_act, fb_domain.cfg, 0, 1, {"hits": 0.0})
    env_id, kwargs, policy = policy_from_run(path)
    module = genome_to_module(genome, "cs", fb_domain.n_obs, fb_domain.n_act)
    assert len(read_network(path).players()) == 1
    env = gymnasium.make(env_id, **kwargs)
    obs, _ = env.reset(seed=5)
    module.reset_memory()
    seen = set()
    for t in range(300):
        got = policy(obs, t == 0)
        with torch.no_grad():
            want = fb_domain.map_actions(module.act(obs)[None])[0]
        assert np.array_equal(got, want), t
        seen.add(tuple(np.atleast_1d(got)))
        obs, _, term, trunc, _ = env.step(got)
        if term or trunc:
            break
    env.close()
    assert len(seen) > 1  # both actions played: the comparison is not of a constant policy
