"""The fused (numba) population step against torch: the activation, the networks, the engine's tables."""

import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.domain import TaskSet
from cskill.evaluation import Genomes, rollout
from cskill.evaluation.engine import GenomePlayer
from cskill.fused import FusedPopulationNet, tanh_array
from cskill.networks import ARCHS, CONTEXT_SIZE, count_params, genome_to_module


def test_fast_tanh_is_within_one_float32_step_of_the_exact_one():
    x = np.linspace(-30, 30, 2_000_001).astype(np.float32)
    exact = np.tanh(x.astype(np.float64))
    y = tanh_array(x)
    assert y.dtype == np.float32
    assert np.abs(y - exact).max() < 7e-8  # float32's spacing below 1 is 6e-8
    assert np.abs(y).max() <= 1.0 and np.array_equal(y, -tanh_array(-x))  # bounded, odd
    tiny = np.float32([1e-30, 1e-8, -1e-8])
    np.testing.assert_allclose(tanh_array(tiny), tiny, rtol=2e-7)  # tanh x = x there, to a float32 step
    special = tanh_array(np.float32([np.nan, np.inf, -np.inf]))
    assert np.isnan(special[0]) and special[1] == 1.0 and special[2] == -1.0  # NaN is not clamped away


def _modules(g, arch, n_obs, n_act, T, dtype):
    nets = [genome_to_module(g[p], arch, n_obs, n_act).to(dtype) for p in range(len(g))]
    for net in nets:
        net.state = (torch.zeros(T, CONTEXT_SIZE, dtype=dtype), torch.zeros(T, CONTEXT_SIZE, dtype=dtype))
    return nets


@pytest.mark.parametrize("arch", ARCHS)
@pytest.mark.parametrize("n_obs,n_act", [(6, 2), (8, 4)])
def test_fused_step_is_as_close_to_the_exact_network_as_torch_float32_is(arch, n_obs, n_act):
    """200 steps (memory carried, a partial reset halfway) of 5 genomes x 3 rollouts: the fused actions
    against float64 ContextSkillNet modules (the exact network), next to torch's own float32 modules."""
    P, T = 5, 3
    g = np.random.default_rng(0).normal(0, 1, (P, count_params(arch, n_obs, n_act))).astype(np.float32)
    fused = FusedPopulationNet(g, arch, n_obs, n_act, T)
    fused.reset(None)
    exact, f32 = _modules(g, arch, n_obs, n_act, T, torch.float64), _modules(g, arch, n_obs, n_act, T, torch.float32)
    rng = np.random.default_rng(1)
    err_fused = err_torch = 0.0
    with torch.no_grad():
        for t in range(200):
            obs = rng.normal(0, 1, (P, T, n_obs)).astype(np.float32)
            if t == 100:
                mask = rng.random((P, T)) < 0.5
                fused.reset(mask.reshape(-1))
                for p in range(P):
                    for net in (exact[p], f32[p]):
                        keep = torch.as_tensor(~mask[p]).unsqueeze(1).to(net.state[0].dtype)
                        net.state = (net.state[0] * keep, net.state[1] * keep)
            ref = np.concatenate([exact[p](torch.from_numpy(obs[p]).double())["action"].numpy() for p in range(P)])
            mine = np.concatenate([f32[p](torch.from_numpy(obs[p]))["action"].numpy() for p in range(P)])
            out = fused.act(obs.reshape(P * T, n_obs))
            assert out.shape == (P * T, n_act) and out.dtype == np.float32
            err_fused = max(err_fused, np.abs(out - ref).max())
            err_torch = max(err_torch, np.abs(mine - ref).max())
            if arch in ("cs", "c"):
                h = np.concatenate([exact[p].state[0].numpy() for p in range(P)])
                assert np.abs(fused.context - h).max() < 2e-5
    assert err_fused < 3e-5 and err_torch < 3e-5
    assert err_fused < 3 * err_torch  # the same float32 accuracy, not a looser one


def test_a_partial_reset_zeroes_only_the_masked_slots():
    g = np.random.default_rng(0).normal(size=(2, count_params("c", 6, 2))).astype(np.float32)
    net = FusedPopulationNet(g, "c", 6, 2, 2)
    net.reset(None)
    net.act(np.random.default_rng(1).random((4, 6), dtype=np.float32))
    before = net.context.copy()
    net.reset(np.array([True, False, False, True]))
    assert (net.context[[0, 3]] == 0).all() and np.array_equal(net.context[[1, 2]], before[[1, 2]])
    assert (before[[1, 2]] != 0).any()


def test_bad_shapes_and_backends_are_refused(fb_domain):
    g = np.zeros((2, count_params("s", 6, 2)), dtype=np.float32)
    with pytest.raises(ValueError, match="shape"):
        FusedPopulationNet(g, "s", 6, 2, 3).act(np.zeros((5, 6), dtype=np.float32))
    with pytest.raises(ValueError, match="genes"):
        FusedPopulationNet(g[:, :-1], "s", 6, 2, 3)
    with pytest.raises(ValueError, match="unknown network backend 'gpu'"):
        GenomePlayer(fb_domain, "s", g, 3, backend="gpu")


@pytest.mark.parametrize("arch", ["cs", "s_large"])
def test_the_fused_engine_gives_the_torch_engine_table(arch, fb_domain, ll_domain):
    """The whole rollout, both backends, on the same episodes: every episode's scores and length equal."""
    for domain, episodes in ((fb_domain, 2), (ll_domain, 1)):
        tasks = domain.training_tasks(np.random.default_rng(3))
        tasks = TaskSet(tasks.names, tasks.params[:, :episodes], tasks.seeds[:, :episodes])
        g = np.random.default_rng(4).normal(0, 1, (6, count_params(arch, domain.n_obs, domain.n_act)))
        fused = rollout(domain, Genomes(arch, g.astype(np.float32)), tasks)
        ref = rollout(domain, Genomes(arch, g.astype(np.float32)), tasks, backend="torch")
        assert set(fused) == set(ref)
        for k in ref:
            np.testing.assert_array_equal(fused[k], ref[k], err_msg=f"{domain.name}: column {k}")
