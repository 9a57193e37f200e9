"""Networks: parameter counts, genome layout both ways, batched equals per-individual modules."""

import gymnasium
import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.networks import (
    ARCHS,
    ContextSkillNet,
    PopulationNet,
    count_params,
    genome_to_module,
    layout,
    module_to_genome,
)


def test_paper_parameter_counts_for_flappy_ball():
    assert [count_params(a, 6, 2) for a in ("cs", "c", "s")] == [1207, 982, 287]
    assert abs(count_params("s_large", 6, 2) - 1207) <= 12


def test_counts_follow_from_sizes():
    # LSTM 4*10*(n+10) + 80; skill 10n + 10 + 55; controller k*20 + 20 + 20a + a
    n, a = 8, 4
    lstm, skill = 40 * (n + 10) + 80, 10 * n + 10 + 55
    assert count_params("cs", n, a) == lstm + skill + 15 * 20 + 20 + 20 * a + a
    assert count_params("c", n, a) == lstm + 10 * 20 + 20 + 20 * a + a
    assert count_params("s", n, a) == skill + 5 * 20 + 20 + 20 * a + a


def test_layout_order_is_documented_and_contiguous():
    names = [s.name for s in layout("cs", 6, 2)]
    assert names[:4] == ["context.weight_ih", "context.weight_hh", "context.bias_ih", "context.bias_hh"]
    assert names[4:8] == ["skill.0.weight", "skill.0.bias", "skill.2.weight", "skill.2.bias"]
    slots = layout("cs", 6, 2)
    assert all(b.offset == a.offset + a.size for a, b in zip(slots, slots[1:]))


@pytest.mark.parametrize("arch", ARCHS)
def test_genome_round_trip(arch):
    g = torch.randn(count_params(arch, 6, 2))
    assert torch.equal(module_to_genome(genome_to_module(g, arch, 6, 2)), g)
    with pytest.raises(ValueError, match="genes"):
        genome_to_module(g[:-1], arch, 6, 2)


@pytest.mark.parametrize("arch", ARCHS)
def test_population_forward_equals_modules(arch):
    P, B, T = 5, 3, 7
    g = torch.randn(P, count_params(arch, 6, 2))
    obs = torch.rand(T, P, B, 6)
    pop = PopulationNet(g, arch, 6, 2)
    pop.reset(None, B)
    nets = [genome_to_module(g[p], arch, 6, 2) for p in range(P)]
    for net in nets:
        net.reset_memory(B)
    with torch.no_grad():
        for t in range(T):
            out = pop.step(obs[t])
            for p, net in enumerate(nets):
                ref = net(obs[t, p])
                torch.testing.assert_close(out["action"][p], ref["action"], rtol=1e-4, atol=1e-5)
                if "context" in ref:
                    torch.testing.assert_close(out["context"][p], ref["context"], rtol=1e-4, atol=1e-5)


def test_partial_memory_reset_zeroes_only_masked_rows():
    g = torch.randn(2, count_params("c", 6, 2))
    pop = PopulationNet(g, "c", 6, 2)
    pop.reset(None, 2)
    pop.step(torch.rand(2, 2, 6))
    mask = torch.tensor([[True, False], [False, False]])
    h = pop.h.clone()
    pop.reset(mask, 2)
    assert torch.all(pop.h[0, 0] == 0) and torch.equal(pop.h[0, 1], h[0, 1]) and torch.equal(pop.h[1], h[1])


def test_module_acts_in_a_plain_gymnasium_loop():
    net = genome_to_module(torch.randn(count_params("cs", 6, 2)), "cs", 6, 2)
    env = gymnasium.make("cskill/FlappyBall-v0")
    obs, _ = env.reset(seed=0)
    net.reset_memory()
    for _ in range(10):
        out = net.act(obs)
        assert out.shape == (2,) and torch.all(out.abs() <= 1)
        obs, *_ = env.step((out > 0).numpy().astype(np.int8))


def test_unknown_architecture_is_refused():
    with pytest.raises(ValueError, match="unknown architecture 'x'"):
        ContextSkillNet("x", 6, 2)
