"""The Ray evaluator on a real local cluster (started and stopped here, loopback only): equality, faults."""

import os
import signal
import threading
import time

import numpy as np
import pytest

from cskill.domain import TaskSet
from cskill.evaluation import EvaluatorError, Genomes, LocalEvaluator
from cskill.networks import count_params

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.cluster  # the cluster tier: Ray clusters and Hydra launchers


@pytest.fixture(scope="module")
def cluster():
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    assert ray.nodes()[0]["NodeManagerAddress"] == "127.0.0.1"  # loopback only (conftest)
    yield
    ray.shutdown()


def _work(domain, P=16, episodes=2, seed=0):
    g = np.random.default_rng(seed).normal(size=(P, count_params("cs", 6, 2))).astype(np.float32)
    t = domain.training_tasks(np.random.default_rng(seed))
    return g, TaskSet(t.names, t.params[:, :episodes], t.seeds[:, :episodes])


def _assert_same(a, b):
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        assert a[k].dtype == b[k].dtype


def test_a_gone_cluster_is_a_clear_error(fb_domain):
    from cskill.evaluation.ray_evaluator import RayEvaluator

    assert not ray.is_initialized()  # runs before the module's cluster starts
    with pytest.raises(EvaluatorError, match="could not reach the Ray cluster"):
        RayEvaluator(fb_domain, address="127.0.0.1:1")


def test_ray_table_is_byte_identical_to_the_in_process_one(cluster, fb_domain):
    from cskill.evaluation.ray_evaluator import RayEvaluator

    g, tasks = _work(fb_domain)
    ev = RayEvaluator(fb_domain, num_actors=2)
    try:
        assert len(ev.actors) == 2
        _assert_same(ev.evaluate(Genomes("cs", g), tasks), LocalEvaluator(fb_domain).evaluate(Genomes("cs", g), tasks))
    finally:
        ev.close()


def test_actors_replaced_every_recycle_after_evaluations_give_the_same_tables(cluster, fb_domain):
    from cskill.evaluation.ray_evaluator import RayEvaluator

    g, tasks = _work(fb_domain, P=8, episodes=1)
    want = LocalEvaluator(fb_domain).evaluate(Genomes("cs", g), tasks)
    ev = RayEvaluator(fb_domain, num_actors=2, recycle_after=1)
    try:
        pids = []
        for _ in range(2):
            _assert_same(ev.evaluate(Genomes("cs", g), tasks), want)
            pids.append(set(ray.get([a.pid.remote() for a in ev.actors])))
        assert ev.recycling.restarts == 1 and len(pids[1]) == 2 and not pids[0] & pids[1]  # new actors, new processes
    finally:
        ev.close()


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_a_killed_actor_is_replaced_and_the_result_unchanged(cluster, fb_domain):
    from cskill.evaluation.ray_evaluator import RayEvaluator

    g, small = _work(fb_domain, P=24, episodes=5, seed=1)
    reps = 20  # seconds of work per actor, so the kill lands inside its job on any machine
    tasks = TaskSet(
        small.names,
        np.tile(small.params, (1, reps, 1)),
        np.concatenate([small.seeds + 1000 * r for r in range(reps)], axis=1),
    )
    want = LocalEvaluator(fb_domain).evaluate(Genomes("cs", g), tasks)
    ev = RayEvaluator(fb_domain, num_actors=2)
    try:
        victim = ray.get(ev.actors[0].pid.remote())
        idle = _cpu_seconds(victim)
        out = {}
        worker = threading.Thread(target=lambda: out.update(table=ev.evaluate(Genomes("cs", g), tasks)))
        worker.start()
        deadline = time.monotonic() + 120
        while _cpu_seconds(victim) < idle + 0.3 and time.monotonic() < deadline:  # the victim is in its job
            time.sleep(0.02)
        assert worker.is_alive(), "the evaluation ended before the kill: make the work larger"
        os.kill(victim, signal.SIGKILL)
        worker.join(timeout=300)
        assert not worker.is_alive() and "table" in out
        assert ray.get(ev.actors[0].pid.remote()) != victim  # a new actor took the job
        _assert_same(out["table"], want)
    finally:
        ev.close()


def test_the_study_evaluates_through_the_same_ray_evaluator(cluster, fb_domain):
    from cskill.evaluation.ray_evaluator import RayEvaluator
    from cskill.network_file import Network
    from cskill.study.grid import study_tasks
    from cskill.study.stats import evaluate_networks

    rng = np.random.default_rng(4)
    nets = [
        Network(f"r{i}", arch, i, rng.normal(size=count_params(arch, 6, 2)).astype(np.float32), fb_domain.cfg, 6, 2)
        for i, arch in enumerate(["cs", "s", "c"])
    ]
    tasks = study_tasks(fb_domain, seed=1, steps=2, episodes=1)
    ev = RayEvaluator(fb_domain, num_actors=2)
    try:
        _assert_same(
            evaluate_networks(nets, fb_domain, tasks, ev),
            evaluate_networks(nets, fb_domain, tasks, LocalEvaluator(fb_domain)),
        )
    finally:
        ev.close()
