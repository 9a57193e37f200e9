"""The random streams of a run (cskill.streams): today's values, and no two of one kind of run alike."""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import numpy as np

from cskill import streams

ROOT = Path(__file__).resolve().parents[1]
SEEDS = (0, 1, 4, 7, 12345)


def _draws(words) -> np.ndarray:
    return np.random.default_rng(words).integers(0, 2**62, 4)


def test_trailing_zeros_do_not_make_another_stream():
    """The fact the keys rest on: NumPy's SeedSequence ignores trailing zero words."""
    assert (_draws([5]) == _draws([5, 0])).all() and (_draws([5, 0]) == _draws([5, 0, 0])).all()
    assert not (_draws([5]) == _draws([5, 1])).all()
    assert streams.key([5, 0, 0]) == streams.key([5]) == (5,)
    assert streams.key([0]) == (0,)


def test_the_streams_keep_the_values_committed_runs_were_made_with():
    assert streams.init(3) == [3, 0x1A17]
    assert streams.validation(3) == [3, 0x7A11D]
    assert streams.recheck(3, 2) == [3, 0x2EC4EC, 2]
    assert streams.baseline_check(3, 2) == [3, 0xC4EC, 2]
    assert streams.baseline_env(3, 1, 2048) == [3, 0xE57, 1, 2048]
    assert streams.baseline_vec_env(3, 2048) == [3, 0xE57, 2048]
    assert streams.baseline_policy(3, 2048) == [3, 2048]
    assert streams.baseline_policy(3, streams.CHECK) == [3, streams.ALIAS, streams.CHECK]  # was check 0's
    assert all(streams.generation(3, g) == [3, g] for g in range(3000))  # every generation a committed run reached
    assert streams.generation(3, 0x1A17) == [3, streams.ALIAS, 0x1A17]  # was the initial population's


def _evolution_keys(seed: int, generations: list[int], rechecks: int) -> list[tuple[tuple, str]]:
    keys = [(streams.key([seed]), "pymoo"), (streams.key(streams.init(seed)), "init")]
    keys += [(streams.key(streams.validation(seed)), "validation")]
    keys += [(streams.key(streams.recheck(seed, k)), f"recheck {k}") for k in range(rechecks)]
    keys += [(streams.key(streams.generation(seed, g)), f"generation {g}") for g in generations]
    return keys


def _reachable_generations() -> list[int]:
    """The first 10,000 generations, and each tag's generation with its neighbours (the only places where a
    generation could meet another stream)."""
    return sorted(set(range(10_000)) | {t + d for t in streams.TAGS for d in (-1, 0, 1)})


def test_no_two_streams_of_an_evolved_run_coincide_but_the_one_listed():
    for seed in SEEDS:
        keys = _evolution_keys(seed, _reachable_generations(), 5)
        counts = Counter(k for k, _ in keys)
        shared = {k: [n for kk, n in keys if kk == k] for k, c in counts.items() if c > 1}
        assert shared == {(seed,): ["pymoo", "generation 0"]}, shared  # streams.SHARED[0]
    assert "pymoo's generator [seed] is generation 0's" in streams.SHARED[0]


def test_no_two_streams_of_a_baseline_run_coincide_but_the_one_listed():
    n_envs, starts = 16, [0, 2048, 4096, 16384, 50412, 2**20]
    for seed in SEEDS:
        keys = [(streams.key(streams.validation(seed)), "validation")]
        keys += [(streams.key(streams.baseline_check(seed, k)), f"check {k}") for k in range(40)]
        for start in starts:
            keys += [(streams.key(streams.baseline_env(seed, i, start)), f"env {i} at {start}") for i in range(n_envs)]
            keys += [(streams.key(streams.baseline_vec_env(seed, start)), f"vec env at {start}")]
            if start:  # the policy is seeded from the stream only on a resume
                keys += [(streams.key(streams.baseline_policy(seed, start)), f"policy at {start}")]
        counts = Counter(k for k, _ in keys)
        shared = {k: sorted(n for kk, n in keys if kk == k) for k, c in counts.items() if c > 1}
        assert shared == {(seed, streams.ENV): ["env 0 at 0", "vec env at 0"]}, shared  # streams.SHARED[1]


def test_generation_streams_draw_other_numbers_than_the_initial_population():
    """The coincidence the module removed: generation 6,679's tasks drew the initial population's numbers."""
    assert not (_draws(streams.generation(0, streams.INIT)) == _draws(streams.init(0))).all()
    assert (_draws(streams.generation(0, 5)) == _draws([0, 5])).all()


def test_no_module_seeds_a_generator_from_a_literal_list_but_this_one():
    """Every stream of cskill/ is made by cskill.streams: no ``default_rng([...])`` or ``SeedSequence([...])`` of
    a list literal elsewhere (a generator from one integer, for a figure's jitter or a bootstrap, is not a
    stream of a run)."""
    found = []
    for path in sorted((ROOT / "cskill").rglob("*.py")):
        if path.name == "streams.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", None) in ("default_rng", "SeedSequence"):
                if node.args and isinstance(node.args[0], ast.List):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert found == []
