"""The rollout engine and the evaluators: the per-episode table, the memory rule, equality with plain loops."""

import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.domain import TaskSet
from cskill.evaluation import Genomes, LocalEvaluator, ProcessEvaluator, mean_scores, plan, rollout
from cskill.networks import count_params
from tests.helpers import plain_episodes


def small_tasks(domain, episodes=2, seed=0):
    tasks = domain.training_tasks(np.random.default_rng(seed))
    return TaskSet(tasks.names, tasks.params[:2, :episodes], tasks.seeds[:2, :episodes])


def plain_loop(domain, genome, arch, tasks, reset_between_episodes=False):
    """(task, episode, hits, pipes, pipe_hits, offscreen_steps) of each episode played by plain loops."""
    return [
        (r["task"], r["episode"], r["hits"], r["pipes"], r["pipe_hits"], r["offscreen_steps"])
        for r in plain_episodes(domain, genome, arch, tasks, reset_between_episodes)
    ]


@pytest.mark.parametrize("arch", ["cs", "c"])
def test_engine_equals_plain_loop_and_carries_memory_within_a_task(arch, fb_domain):
    torch.manual_seed(0)
    g = torch.randn(3, count_params(arch, 6, 2)).numpy()
    tasks = small_tasks(fb_domain)
    table = rollout(fb_domain, Genomes(arch, g), tasks)
    assert len(table["f0"]) == 3 * 2 * 2
    for p in range(3):
        rows = plain_loop(fb_domain, g[p], arch, tasks)
        m = table["individual"] == p
        mine = list(
            zip(*(table[k][m].tolist() for k in ("task", "episode", "f0", "f1", "pipe_hits", "offscreen_steps")))
        )
        assert mine == rows
    # with memory zeroed every episode instead, some result changes: the memory is really carried
    assert any(
        plain_loop(fb_domain, g[p], arch, tasks, True) != plain_loop(fb_domain, g[p], arch, tasks) for p in range(3)
    )


def test_table_columns_and_means(fb_domain):
    g = np.random.default_rng(1).normal(size=(4, count_params("s", 6, 2))).astype(np.float32)
    tasks = small_tasks(fb_domain)
    table = rollout(fb_domain, Genomes("s", g), tasks)
    assert set(table) >= {
        "individual",
        "task",
        "episode",
        "f0",
        "f1",
        "seed",
        "length",
        "flap",
        "gravity",
        "pipe_hits",
        "offscreen_steps",
    }
    assert (table["length"] == 500).all()
    np.testing.assert_array_equal(table["f0"], table["pipe_hits"] + 5 * table["offscreen_steps"])
    np.testing.assert_array_equal(table["seed"], np.tile(tasks.seeds.reshape(-1), 4))
    F = mean_scores(table, 4)
    for p in range(4):
        assert F[p, 0] == pytest.approx(table["f0"][table["individual"] == p].mean())


def test_every_individual_meets_the_same_episodes(fb_domain):
    g = np.zeros((3, count_params("s", 6, 2)), dtype=np.float32)  # three identical nets
    table = rollout(fb_domain, Genomes("s", g), small_tasks(fb_domain))
    by_ind = [table["f0"][table["individual"] == p] for p in range(3)]
    assert all(np.array_equal(by_ind[0], b) for b in by_ind[1:])


def test_process_evaluator_equals_local(fb_domain):
    g = np.random.default_rng(2).normal(size=(5, count_params("cs", 6, 2))).astype(np.float32)
    tasks = small_tasks(fb_domain, episodes=1)
    local = LocalEvaluator(fb_domain).evaluate(Genomes("cs", g), tasks)
    pool = ProcessEvaluator(fb_domain, 2)
    try:
        remote = pool.evaluate(Genomes("cs", g), tasks)
    finally:
        pool.close()
    assert set(local) == set(remote)
    for k in local:
        np.testing.assert_array_equal(local[k], remote[k])


def test_restarted_workers_give_the_same_tables(ll_domain):
    """recycle_after=1: new worker processes for every evaluation (LunarLander's Box2D leaks per reset),
    and the tables are the in-process evaluator's, evaluation after evaluation."""
    g = np.random.default_rng(3).normal(size=(4, count_params("cs", 8, 4))).astype(np.float32)
    tasks = [small_tasks(ll_domain, episodes=1, seed=s) for s in (0, 1)]
    local = [LocalEvaluator(ll_domain).evaluate(Genomes("cs", g), t) for t in tasks]
    pool = ProcessEvaluator(ll_domain, 2, recycle_after=1)
    pids = []
    try:
        for t, want in zip(tasks, local):
            got = pool.evaluate(Genomes("cs", g), t)
            pids.append(pool.worker_pids())
            assert set(got) == set(want)
            for k in want:
                np.testing.assert_array_equal(got[k], want[k])
    finally:
        pool.close()
    assert pool.recycling.restarts == 1 and all(len(p) == 2 for p in pids)
    assert not set(pids[0]) & set(pids[1])  # fresh processes for the second evaluation
    with pytest.raises(ValueError, match="recycle_after=-1"):
        ProcessEvaluator(ll_domain, 2, recycle_after=-1)


def test_recycling_replaces_the_workers_before_every_nth_evaluation_and_never_at_zero():
    from cskill.config import EvaluatorConfig
    from cskill.evaluation.evaluators import RECYCLE_AFTER, Recycling

    assert EvaluatorConfig().recycle_after == RECYCLE_AFTER  # the config's default is the evaluators'
    every3 = Recycling(3)
    assert [every3.due() for _ in range(10)] == [False, False, False, True, False, False, True, False, False, True]
    assert every3.restarts == 3
    never = Recycling(0)
    assert not any(never.due() for _ in range(1000)) and never.restarts == 0


def test_the_in_process_evaluator_plays_on_one_thread_and_gives_the_callers_back(fb_domain):
    """As the workers do, it plays on one torch thread (seen from its progress callback, called between jobs);
    the caller's own setting is untouched by building it and restored after it has played."""
    from cskill.networks import count_params

    torch.set_num_threads(2)
    try:
        ev = LocalEvaluator(fb_domain)
        assert torch.get_num_threads() == 2
        seen: list[int] = []
        genomes = np.zeros((2, count_params("s", 6, 2)), np.float32)
        ev.evaluate(
            Genomes("s", genomes),
            fb_domain.fixed_tasks(fb_domain.nominal()[None], 1, 0),
            lambda n: seen.append(torch.get_num_threads()),
        )
        assert seen and set(seen) == {1} and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)


def test_plan_covers_everything_once_in_a_multiple_of_the_workers():
    for P, T, W, slots in [(192, 4, 2, 4096), (6, 10_000, 2, 4096), (3, 7, 2, 4), (1, 5, 4, 2), (96, 4, 1, 4096)]:
        jobs = plan(P, T, W, slots)
        cover = np.zeros((P, T), dtype=int)
        for pop, tasks in jobs:
            cover[pop, tasks] += 1
            assert (pop.stop - pop.start) * (tasks.stop - tasks.start) <= max(slots, pop.stop - pop.start)
        assert (cover == 1).all()
        assert len(jobs) % W == 0
    assert plan(192, 4, 2) == [(slice(0, 96), slice(0, 4)), (slice(96, 192), slice(0, 4))]  # one slice per worker


def test_nan_genome_is_refused_clearly(fb_domain):
    g = np.full((1, count_params("s", 6, 2)), np.nan, dtype=np.float32)
    with pytest.raises(FloatingPointError, match="NaN"):
        rollout(fb_domain, Genomes("s", g), small_tasks(fb_domain, episodes=1))


def test_action_mapping_per_space(fb_domain, ll_domain):
    from cskill.config import load_domain
    from cskill.domain import Domain

    out = torch.tensor([[0.3, -0.2, 0.9, 0.1], [-0.5, -0.1, -0.3, -0.9]])
    np.testing.assert_array_equal(ll_domain.map_actions(out), [2, 1])  # argmax -> Discrete(4)
    np.testing.assert_array_equal(fb_domain.map_actions(out[:, :2]), [[1, 0], [0, 0]])  # > 0 fires
    llc = Domain(load_domain("llc"))
    a = llc.map_actions(out[:, :2])
    assert a.dtype == np.float32 and np.array_equal(a, out[:, :2].numpy())  # tanh outputs as they are
