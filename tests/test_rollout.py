"""The rollout engine: the per-episode table, the memory rule, equality with plain loops."""

import gymnasium
import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.domain import TaskSet
from cskill.networks import count_params, genome_to_module
from cskill.rollout import LocalEvaluator, ProcessEvaluator, fitness, rollout


def small_tasks(domain, episodes=2, seed=0):
    tasks = domain.training_tasks(np.random.default_rng(seed))
    return TaskSet(tasks.names, tasks.params[:2, :episodes], tasks.seeds[:2, :episodes])


def plain_loop(genome, arch, tasks, domain, reset_between_episodes=False):
    """One module, one single env, Python loops: the reference the engine must equal."""
    net = genome_to_module(genome, arch, 6, 2)
    env = gymnasium.make("cskill/FlappyBall-v0")
    rows = []
    for t in range(tasks.n_tasks):
        net.reset_memory()
        for e in range(tasks.seeds.shape[1]):
            if reset_between_episodes:
                net.reset_memory()
            params = dict(zip(tasks.names, tasks.params[t, e]))
            obs, _ = env.reset(seed=int(tasks.seeds[t, e]), options={"params": params})
            done = False
            while not done:
                a = (net.act(obs) > 0).numpy().astype(np.int8)
                obs, _, term, trunc, info = env.step(a)
                done = term or trunc
            rows.append((t, e, info["hits"], info["pipes"]))
    return rows


@pytest.mark.parametrize("arch", ["cs", "c"])
def test_engine_equals_plain_loop_and_carries_memory_within_a_task(arch, fb_domain):
    torch.manual_seed(0)
    g = torch.randn(3, count_params(arch, 6, 2)).numpy()
    tasks = small_tasks(fb_domain)
    table = rollout(g, tasks, fb_domain, arch)
    assert len(table["f0"]) == 3 * 2 * 2
    for p in range(3):
        rows = plain_loop(g[p], arch, tasks, fb_domain)
        mine = [(t, e, h, q) for i, t, e, h, q in zip(table["individual"], table["task"], table["episode"],
                                                       table["f0"], table["f1"]) if i == p]
        assert mine == rows
    # with memory zeroed every episode instead, some result changes: the memory is really carried
    differs = any(plain_loop(g[p], arch, tasks, fb_domain, reset_between_episodes=True)
                  != plain_loop(g[p], arch, tasks, fb_domain) for p in range(3))
    assert differs


def test_table_columns_and_fitness(fb_domain):
    g = np.random.default_rng(1).normal(size=(4, count_params("s", 6, 2))).astype(np.float32)
    tasks = small_tasks(fb_domain)
    table = rollout(g, tasks, fb_domain, "s")
    assert set(table) >= {"individual", "task", "episode", "f0", "f1", "seed", "length", "flap", "gravity"}
    assert (table["length"] == 500).all()
    np.testing.assert_array_equal(table["seed"], np.tile(tasks.seeds.reshape(-1), 4))
    F = fitness(table, 4)
    for p in range(4):
        assert F[p, 0] == pytest.approx(table["f0"][table["individual"] == p].mean())


def test_every_individual_meets_the_same_episodes(fb_domain):
    g = np.zeros((3, count_params("s", 6, 2)), dtype=np.float32)  # three identical nets
    table = rollout(g, small_tasks(fb_domain), fb_domain, "s")
    by_ind = [table["f0"][table["individual"] == p] for p in range(3)]
    assert all(np.array_equal(by_ind[0], b) for b in by_ind[1:])


def test_process_evaluator_equals_local(fb_domain):
    g = np.random.default_rng(2).normal(size=(5, count_params("cs", 6, 2))).astype(np.float32)
    tasks = small_tasks(fb_domain, episodes=1)
    local = LocalEvaluator(fb_domain, "cs").evaluate(g, tasks)
    pool = ProcessEvaluator(fb_domain, "cs", 2)
    try:
        remote = pool.evaluate(g, tasks)
    finally:
        pool.close()
    for k in local:
        np.testing.assert_array_equal(local[k], remote[k])


def test_nan_genome_is_refused_clearly(fb_domain):
    g = np.full((1, count_params("s", 6, 2)), np.nan, dtype=np.float32)
    with pytest.raises(FloatingPointError, match="NaN"):
        rollout(g, small_tasks(fb_domain, episodes=1), fb_domain, "s")
