"""The peer bench (bench/bench_peers.py): the same network on every side, and a clear line without the extra."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from bench import bench_peers

ROOT = Path(__file__).resolve().parents[1]


def _bench(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "bench", *args], cwd=ROOT, env=env, capture_output=True, text=True)


@pytest.mark.skipif(not bench_peers.missing(), reason="the peers extra is installed here")
def test_without_the_extra_the_peer_bench_says_what_to_install_in_one_line():
    res = _bench("peers")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines() == [
        f"the peer bench needs {', '.join(bench_peers.missing())}: pip install '.[peers]' (evotorch, jax, evosax, "
        "gymnax)"
    ]


def test_an_unknown_bench_is_refused_with_the_usage():
    res = _bench("pears")
    assert res.returncode == 1 and "usage: python -m bench [peers | trainer]" in res.stderr


@pytest.mark.parametrize("domain", ["cartpole", "ll"])
def test_evotorchs_module_with_the_flat_vector_plays_exactly_this_packages_network(domain):
    """The population EvoTorch is handed: each flat vector, loaded into EvoTorch's module in its parameter order,
    gives this package's ContextSkillNet outputs step for step (memory carried), so both sides play one network."""
    d, modules = bench_peers._modules(domain)
    flat = bench_peers._evotorch_solutions(modules[:3])
    assert flat.shape == (3, sum(p.numel() for p in modules[0].parameters()))
    obs = torch.as_tensor(np.random.default_rng(0).normal(0, 1, (20, d.n_obs)), dtype=torch.float32)
    for vector, ours in zip(flat, modules[:3]):
        theirs = bench_peers._cs_module(d.n_obs, d.n_act)
        torch.nn.utils.vector_to_parameters(torch.as_tensor(vector), theirs.parameters())
        ours.reset_memory()
        h = None
        with torch.no_grad():
            for x in obs:
                a, h = theirs(x[None], h)
                torch.testing.assert_close(a, ours(x[None])["action"], rtol=1e-5, atol=1e-6)


def test_the_population_is_the_committed_network_with_small_noise():
    pop = bench_peers.genomes("cartpole")
    assert pop.shape[0] == bench_peers.POPULATION and pop.dtype == np.float32
    noise = pop[1:] - pop[0]
    assert np.abs(noise).max() < 0.1 and noise.std() == pytest.approx(0.01, rel=0.05)
