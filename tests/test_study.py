"""The generalization study: the grid, paired episodes, seed-level statistics and PCA/MSD by hand, end to end."""

import dataclasses
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cskill.config import load_domain
from cskill.domain import Domain
from cskill.evaluation import LocalEvaluator
from cskill.network_file import Network
from cskill.networks import count_params
from cskill.study.behaviour import msd, pca_project
from cskill.study.grid import grid_points, study_tasks
from cskill.study.results import StudyResults
from cskill.study.stats import (
    claim,
    compare_episodes,
    evaluate_networks,
    paired,
    paper_view,
    seed_summary,
    seed_tests,
    validation_choice,
    wilcoxon,
)
from tests.helpers import run_summary

ROOT = Path(__file__).resolve().parent.parent


def net(run, arch, seed, domain, validation=None, met=True, genome=None):
    summary = run_summary(arch, seed, met, validation)
    return Network(run, arch, seed, genome, domain.cfg, domain.n_obs, domain.n_act, summary=summary)


@pytest.mark.parametrize("name,size,steps", [("fb", 10**4, 10), ("ll", 8000, 20)])
def test_grid_covers_the_generalization_box_with_all_parameters_varied(name, size, steps):
    domain = Domain(load_domain(name))
    pts = grid_points(domain)
    assert pts.shape == (size, len(domain.names))
    for j, pname in enumerate(domain.names):
        lo, hi = domain.cfg.parameters[pname].general
        assert pts[:, j].min() == lo and pts[:, j].max() == hi and len(np.unique(pts[:, j])) == steps
    assert len(np.unique(pts, axis=0)) == size
    tasks = study_tasks(domain, seed=1)
    assert tasks.seeds.shape == (size, 3)  # 3 episodes per grid point: FB 3e4, LL 24e3 per network
    np.testing.assert_array_equal(tasks.seeds, study_tasks(domain, seed=1).seeds)
    assert not np.array_equal(tasks.seeds, study_tasks(domain, seed=2).seeds)


def test_distance_from_the_training_ranges_by_hand():
    """LL: main trains in [18, 22] of [10, 30], side in [0.9, 1.1] of [0.5, 1.5], mass in [7.2, 8.8] of [4, 12]."""
    from types import SimpleNamespace

    from cskill.study.stats import SHELLS, by_distance, shell_of, train_distance

    domain = Domain(load_domain("ll"))
    points = {
        "main": [20.0, 22.0, 14.0, 30.0, 22.0 + 8 / 3, 20.0, 19.0],
        "side": [1.0, 1.0, 1.0, 1.0, 1.0, 1.5, 0.8],
        "mass": [8.0, 8.0, 8.0, 8.0, 8.0, 8.0, 5.6],
    }
    # nominal; on a training bound; halfway out below; on the edge; a third out; side on its edge;
    # side a quarter out and mass half out (the larger counts)
    d = train_distance(points, domain)
    np.testing.assert_allclose(d, [0, 0, 0.5, 1, 1 / 3, 1, 0.5])
    np.testing.assert_array_equal(shell_of(d), [0, 0, 2, 3, 1, 3, 2])
    n = len(d)
    table = {
        **{k: np.tile(v, 2) for k, v in points.items()},
        "task": np.tile(np.arange(n), 2),
        "network": np.repeat([0, 1], n),
        "f0": np.arange(2 * n, dtype=float),
        "f1": np.zeros(2 * n),
    }
    nets = [SimpleNamespace(arch="cs", seed=0, kind="evolved"), SimpleNamespace(arch="cs", seed=1, kind="evolved")]
    bd = by_distance(table, nets, domain)
    assert bd["points"] == dict(zip(SHELLS, [2, 1, 2, 2]))
    reward = bd["groups"]["cs"]["reward"]
    assert reward["inside"]["per_seed"] == {0: 0.5, 1: 7.5}  # episodes 0, 1 and 7, 8
    assert reward["2/3-1 out"]["mean"] == pytest.approx((4 + 11) / 2)  # episodes 3, 5 and 10, 12: 4 and 11
    assert reward["2/3-1 out"]["std"] == pytest.approx(np.std([4, 11], ddof=1))
    # the safety rule (reward >= 200) per episode: every other episode lands
    bd = by_distance({**table, "f0": np.where(np.arange(2 * n) % 2 == 0, 250.0, 0.0)}, nets, domain)
    assert bd["safety"] == "reward >= 200"
    share = bd["groups"]["cs"]["safe_share"]
    assert share["inside"]["per_seed"] == {0: 0.5, 1: 0.5}  # episodes 0 (safe), 1; 7, 8 (safe)
    assert share["2/3-1 out"]["per_seed"] == {0: 0.0, 1: 1.0}  # episodes 3, 5; 10, 12
    assert share["all"]["per_seed"] == {0: 4 / 7, 1: 3 / 7}


def test_every_network_meets_exactly_the_same_episodes(fb_domain):
    rng = np.random.default_rng(0)
    nets = [
        net(f"r{i}", arch, 0, fb_domain, genome=rng.normal(size=count_params(arch, 6, 2)).astype(np.float32))
        for i, arch in enumerate(["cs", "s", "cs"])
    ]
    tasks = study_tasks(fb_domain, seed=3, steps=2, episodes=2)
    table = evaluate_networks(nets, fb_domain, tasks, LocalEvaluator(fb_domain))
    cols = [
        np.stack([table[k][table["network"] == i] for k in ("task", "episode", "seed", "flap", "drag")])
        for i in range(3)
    ]
    np.testing.assert_array_equal(cols[0], cols[1])
    np.testing.assert_array_equal(cols[0], cols[2])
    assert len(table["f0"]) == 3 * 16 * 2


class _Counting:
    """The real local evaluator, counting its calls; ``stop_at`` raises KeyboardInterrupt at that call (Ctrl-C)."""

    def __init__(self, domain, stop_at=None):
        self.inner, self.calls, self.stop_at = LocalEvaluator(domain), 0, stop_at

    def evaluate(self, *args, **kwargs):
        self.calls += 1
        if self.calls == self.stop_at:
            raise KeyboardInterrupt
        return self.inner.evaluate(*args, **kwargs)


@pytest.mark.parametrize("name", ["fb", "ll"])
def test_the_episode_cache_resumes_an_interrupted_study_and_misses_on_any_change(name, request, tmp_path, monkeypatch):
    from cskill.study import episode_cache

    domain = request.getfixturevalue(f"{name}_domain")
    rng = np.random.default_rng(1)
    nets = [
        net(
            f"r{i}",
            arch,
            i,
            domain,
            genome=rng.normal(size=count_params(arch, domain.n_obs, domain.n_act)).astype(np.float32),
        )
        for i, arch in enumerate(["cs", "s", "cs"])
    ]
    tasks = study_tasks(domain, seed=3, steps=2, episodes=2)
    plain = evaluate_networks(nets, domain, tasks, LocalEvaluator(domain))  # batched per architecture
    cache = tmp_path / "episodes"

    def run(nets, tasks, stop_at=None):
        ev = _Counting(domain, stop_at)
        return evaluate_networks(nets, domain, tasks, ev, cache_dir=cache, batch_episodes=1), ev.calls

    with pytest.raises(KeyboardInterrupt):  # one network per batch: interrupted while playing the second
        run(nets, tasks, stop_at=2)
    assert len(list(cache.glob(f"{name}_*.npz"))) == 1 and not list(cache.glob("*.tmp*"))
    for expected_calls in (2, 0):  # resumed: only the two unplayed networks; then nothing at all
        table, calls = run(nets, tasks)
        assert calls == expected_calls
        assert table.keys() == plain.keys()
        for k in plain:  # one network at a time or all at once, from the cache or not: the same episodes
            np.testing.assert_array_equal(table[k], plain[k], err_msg=k)
    changed = [nets[0], nets[1], net("r2", "cs", 2, domain, genome=nets[2].genome + np.float32(0.01))]
    assert run(changed, tasks)[1] == 1  # another genome is another network
    assert run(nets, study_tasks(domain, seed=4, steps=2, episodes=2))[1] == 3  # other episodes: all new
    victim = sorted(cache.glob(f"{name}_s_seed1_*.npz"))
    assert len(victim) == 2  # seeds 3 and 4
    for v in victim:
        v.write_bytes(v.read_bytes()[:40])  # truncated (a crash mid-write of some other tool)
    table, calls = run(nets, tasks)
    assert calls == 1 and np.array_equal(table["f0"], plain["f0"])  # played again, overwritten
    assert run(nets, tasks)[1] == 0
    before = episode_cache.code_fingerprint(domain)  # the source of what plays an episode is in the key
    monkeypatch.setattr(episode_cache, "PLAYING_MODULES", (*episode_cache.PLAYING_MODULES, "cskill.study.grid"))
    assert episode_cache.code_fingerprint(domain) != before
    assert run(nets, tasks)[1] == 3


def test_wilcoxon_against_hand_computed_values():
    st = wilcoxon(np.array([1.0, 2.0, -3.0, 4.0, 5.0, 0.0]))
    # zero dropped; |d| ranks 1..5; W+ = 1+2+4+5 = 12, W- = 3; effect (12-3)/15
    assert (st["n"], st["n_nonzero"], st["W_plus"], st["W_minus"]) == (6, 5, 12.0, 3.0)
    assert st["effect"] == pytest.approx(0.6)
    # exact two-sided p: subsets of {1..5} with rank sum <= 3 are 5 of 32 -> 2 * 5/32
    assert st["p"] == pytest.approx(10 / 32)


def _table(per_network):
    """A fixed table: networks x tasks (one episode each), columns given per network."""
    rows = {k: [] for k in ("network", "task", "episode", "f0", "f1", "pipe_hits", "offscreen_steps")}
    for n, (f0, f1) in enumerate(per_network):
        for t, (a, b) in enumerate(zip(f0, f1)):
            for k, v in zip(rows, (n, t, 0, a, b, a, 0)):
                rows[k].append(v)
    return {k: np.array(v, dtype=float if k not in ("network", "task", "episode") else int) for k, v in rows.items()}


def test_seed_level_statistics_on_a_fixed_table_against_hand_worked_values(fb_domain):
    # three seeds each of cs and s; each network's episodes have the means below
    cs_means, s_means = [1.0, 2.0, 3.0], [4.0, 6.0, 8.0]
    per_net = [([m - 1, m + 1], [20, 20]) for m in cs_means] + [([m - 1, m + 1], [10, 12]) for m in s_means]
    table = _table(per_net)
    nets = [net(f"c{i}", "cs", i, fb_domain) for i in range(3)] + [net(f"s{i}", "s", i, fb_domain) for i in range(3)]
    summary = seed_summary(table, nets, fb_domain, seed=0, n_boot=2000)
    cs = summary["cs"]["hits"]
    assert cs["mean"] == pytest.approx(2.0) and cs["std"] == pytest.approx(1.0)  # sample std of 1, 2, 3
    assert cs["per_seed"] == {0: 1.0, 1: 2.0, 2: 3.0}
    assert cs["median_of_medians"] == pytest.approx(2.0)
    assert 1.0 <= cs["ci95"][0] <= cs["ci95"][1] <= 3.0
    tests = seed_tests(summary, fb_domain, seed=0, n_boot=2000)
    hits = tests["cs-s"]["hits"]
    assert hits["mean_diff"] == pytest.approx(2.0 - 6.0)
    # exact permutation test: of the C(6,3) = 20 splits, only the observed one and its mirror are as extreme
    assert hits["perm_exact"] and hits["perm_p"] == pytest.approx(2 / 20)
    assert hits["mw_U"] == 0.0 and hits["mw_p"] == pytest.approx(stats.mannwhitneyu([1, 2, 3], [4, 6, 8]).pvalue)
    assert hits["ci95"][1] < 0 and not hits["first_better"]  # better, but p = 0.1 is not < 0.05
    # effect sizes: pooled sd sqrt((2 * 1 + 2 * 4) / 4) = sqrt(2.5), Hedges' J = 1 - 3 / (4 * 6 - 9) = 0.8;
    # every cs seed has fewer hits than every s seed
    assert hits["hedges_g"] == pytest.approx(-4 / np.sqrt(2.5) * 0.8)
    assert hits["prob_first_better"] == 1.0
    pipes = tests["cs-s"]["pipes"]
    assert pipes["mean_diff"] == pytest.approx(9.0) and pipes["perm_p"] == pytest.approx(2 / 20)
    assert np.isnan(pipes["hedges_g"]) and pipes["prob_first_better"] == 1.0  # no spread: g undefined; max sense
    one = seed_tests(seed_summary(table, nets[:1] + nets[3:4], fb_domain, 0, 2000), fb_domain, 0, 2000)
    assert np.isnan(one["cs-s"]["hits"]["perm_p"]) and "fewer than 2 seeds" in one["cs-s"]["hits"]["note"]


def test_the_claim_is_read_off_the_seed_tests_per_analysis_pair_and_objective(fb_domain):
    from cskill.study.report import claim_lines

    # 4 CS seeds with hits 1..4 and 10 pipes; 4 C seeds with hits 5..8 and 20 pipes; S: one seed met the rule
    # (hits 2.5), one missed it (hits 3.5), both 10 pipes
    rows = (
        [("cs", i, True, 1.0 + i, 10) for i in range(4)]
        + [("c", i, True, 5.0 + i, 20) for i in range(4)]
        + [("s", 0, True, 2.5, 10), ("s", 1, False, 3.5, 10)]
    )
    table = _table([([h - 1, h + 1], [p, p]) for _, _, _, h, p in rows])
    nets = [net(f"{a}{i}", a, i, fb_domain, met=met) for a, i, met, _, _ in rows]
    summary, every = (seed_summary(table, nets, fb_domain, 0, 1000, by_arch=b) for b in (False, True))
    st = {
        "groups": summary,
        "seed_tests": seed_tests(summary, fb_domain, 0, 1000),
        "all_runs": {"groups": every, "seed_tests": seed_tests(every, fb_domain, 0, 1000)},
    }
    c = claim(st, fb_domain)
    assert set(c) == {"primary", "all_runs"}  # no references in this study: no feasible-part analyses
    got = {(r["pair"], r["objective"]): r for r in c["primary"]["rows"]}
    # CS vs C: the exact permutation p of a complete separation of 4 + 4 seeds is 2 / C(8, 4) = 2 / 70
    assert got["cs-c", "hits"]["verdict"] == "holds" and got["cs-c", "hits"]["perm_p"] == pytest.approx(2 / 70)
    # Hedges' g: both groups' sample variance 5/3, J = 1 - 3 / (4 * 8 - 9)
    assert got["cs-c", "hits"]["hedges_g"] == pytest.approx(-4 / np.sqrt(5 / 3) * (1 - 3 / 23))
    assert got["cs-c", "pipes"]["verdict"] == "reversed"  # fewer pipes (a 'max' objective), p = 2 / 70
    assert got["cs-c", "pipes"]["prob_first_better"] == 0.0
    # CS vs S: one S seed met the rule, so the paper's grouping has no test
    assert got["cs-s", "hits"]["verdict"] == "not testable" and got["cs-s", "hits"]["seeds"] == [4, 1]
    assert c["primary"]["tests"] == 2
    assert {r["pair"] for r in c["primary"]["rows"]} == {"cs-c", "cs-s"}  # no PPO-trained groups, no rows of theirs
    # each verdict's power: the pooled per-seed spread, the smallest detectable difference, the other p
    from cskill.study.power import detectable_difference

    row = got["cs-c", "hits"]
    assert row["pooled_sd"] == pytest.approx(np.sqrt(5 / 3))
    assert row["detectable_80"] == detectable_difference(4, 4, np.sqrt(5 / 3)) and 0 < row["detectable_80"] < 10
    assert row["perm_p_abs"] == pytest.approx(row["perm_p"])  # equal groups: both two-sided p agree
    assert "detectable_80" not in got["cs-s", "hits"]  # 4 vs 1: no test, no power
    every_rows = {(r["pair"], r["objective"]): r for r in c["all_runs"]["rows"]}
    assert every_rows["cs-s", "hits"]["verdict"] == "not reproduced" and every_rows["cs-s", "hits"]["seeds"] == [4, 2]
    assert every_rows["cs-s", "hits"]["perm_p"] >= 0.05 and every_rows["cs-s", "pipes"]["verdict"] == "not reproduced"
    assert c["all_runs"]["tests"] == 4
    # no C run met its rule: the pair is not testable, with 0 seeds on that side
    nets_c = [net(n.run, n.arch, n.seed, fb_domain, met=n.arch != "c") for n in nets]
    summary = seed_summary(table, nets_c, fb_domain, 0, 1000)
    none = claim({"groups": summary, "seed_tests": seed_tests(summary, fb_domain, 0, 1000)}, fb_domain)
    assert [(r["verdict"], r["seeds"]) for r in none["primary"]["rows"] if r["pair"] == "cs-c"] == [
        ("not testable", [4, 0])
    ] * 2
    md = "\n".join(claim_lines(StudyResults.from_dict({"domain": "fb", "groups": summary, "claim": c})))
    assert f"| {row['mean_diff']:.3f} [" in md and f"| {row['detectable_80']:.3f} |" in md
    assert "`primary`: runs that met their rule (the paper's grouping); a family of 2 tests (fb/primary)." in md
    assert "| cs-c | hits (min) | **holds** | 4 vs 4 |" in md and "| cs-c | pipes (max) | **reversed** |" in md


def test_the_claim_is_read_for_the_ppo_trained_architectures_when_a_study_has_them(fb_domain):
    """algo=ppo_arch's groups (ppo-cs, ppo-c, ppo-s): the claim among them beside the evolved one, and the
    seed tests of each architecture against its evolved twin; 2 vs 2 seeds can give no p below 0.05."""
    rows = (
        [("cs", i, 1.0 + i) for i in range(2)]
        + [("ppo-cs", i, 1.0 + i) for i in range(4)]
        + [("ppo-c", i, 5.0 + i) for i in range(4)]
        + [("ppo-s", i, 2.0 + i) for i in range(2)]
    )
    table = _table([([h - 1, h + 1], [10, 10]) for _, _, h in rows])
    nets = [net(f"{a}{i}", a, i, fb_domain) for a, i, _ in rows]
    summary = seed_summary(table, nets, fb_domain, 0, 1000)
    tests = seed_tests(summary, fb_domain, 0, 1000)
    assert {"ppo-cs-ppo-c", "ppo-cs-ppo-s", "ppo-c-ppo-s", "cs-ppo-cs"} <= set(tests)
    c = claim({"groups": summary, "seed_tests": tests}, fb_domain)
    got = {(r["pair"], r["objective"]): r for r in c["primary"]["rows"]}
    assert {p for p, _ in got} == {"cs-c", "cs-s", "ppo-cs-ppo-c", "ppo-cs-ppo-s"}
    assert got["ppo-cs-ppo-c", "hits"]["verdict"] == "holds" and got["ppo-cs-ppo-c", "hits"]["seeds"] == [4, 4]
    assert got["cs-c", "hits"]["verdict"] == "not testable"  # no evolved C here
    assert got["ppo-cs-ppo-s", "hits"]["detectable_80"] == float("inf")  # 4 vs 2: smallest p 2/15 > 0.05


def test_difference_histograms_name_groups_whose_names_hold_a_hyphen(fb_domain):
    """ppo-cs vs ppo-c: the pair's groups are kept apart, not read back from a "ppo-cs-ppo-c" string."""
    from cskill.study import figures
    from cskill.study.pipeline import _histogram_pairs

    rows = [("cs", i) for i in range(2)] + [("ppo-cs", i) for i in range(2)] + [("ppo-c", i) for i in range(2)]
    table = _table([([1.0 + k, 2.0], [10, 11]) for k in range(len(rows))])
    nets = [net(f"{a}{i}", a, i, fb_domain) for a, i in rows]
    pairs = _histogram_pairs(nets, fb_domain)
    assert {p[0] for p in pairs} == {("ppo-cs", "ppo-c"), ("cs", "ppo-cs")}
    fig = figures.difference_histograms(table, fb_domain, pairs)
    titles = {ax.get_title() for ax in fig.axes}
    assert "PPO-CS - PPO-C: hits (left is better for PPO-CS)" in titles
    assert "CS - PPO-CS: pipes (right is better for CS)" in titles


def test_a_run_with_its_rule_off_is_finished_at_its_budget(fb_domain, tmp_path):
    """stop_early=false (the driving code's 500 generations, the authors' public script's 250): the run's
    result is its budget's, so its network is in its architecture's group, whether or not some individual met
    the rule on the way; an older summary without the key is read from the run's config.yaml."""
    import yaml

    from cskill.study.runs import _stop_early, finished, group

    assert not finished(net("a", "cs", 0, fb_domain, met=False))
    off = net("b", "cs", 0, fb_domain, met=False)
    off.summary = dataclasses.replace(off.summary, stop_early=False)
    assert finished(off) and group(off) == "cs"
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"stop_early": False}))
    assert _stop_early(tmp_path) is False and _stop_early(tmp_path / "nothing") is True


def test_the_pairs_of_a_study_with_ablations():
    from cskill.study.stats import pairs_of

    names = {"cs", "c", "s", "cs@public", "c@public", "s@public-unfinished", "recurrent_ppo"}
    got = pairs_of(names)
    assert ("cs@public", "c@public") in got and ("cs@public", "cs") in got and ("c@public", "c") in got
    assert not any("unfinished" in a or "unfinished" in b for a, b in got)  # an unfinished group is no pair
    assert ("cs@public", "recurrent_ppo") not in got  # an ablation is compared within itself and to its twin
    assert pairs_of({"cs", "c", "s"}) == [("cs", "s"), ("cs", "c"), ("c", "s")]  # no ablation: as before


def test_episode_pairing_and_descriptive_comparison(fb_domain):
    cs = ([0, 0, 1, 0, 2, 0, 0, 1], [20, 21, 19, 22, 18, 20, 21, 20])
    s = ([5, 3, 4, 6, 2, 8, 1, 9], [10, 12, 9, 8, 15, 7, 11, 6])
    table = _table([cs, s])
    np.testing.assert_array_equal(paired(table, 0, 1, "f0"), np.subtract(cs[0], s[0]))
    nets = [net("a", "cs", 0, fb_domain), net("b", "s", 0, fb_domain)]
    res = compare_episodes(table, nets, fb_domain)
    hits, pipes = res["cs-s"]["hits"], res["cs-s"]["pipes"]
    # hits differences -5 -3 -3 -6 0 -8 -1 -8: the zero is dropped, all others negative -> effect -1
    assert hits["pooled"]["n_nonzero"] == 7 and hits["pooled"]["W_plus"] == 0.0
    assert hits["pooled"]["effect"] == -1.0 and hits["pooled"]["median_diff"] == -4.0
    assert pipes["pooled"]["effect"] == 1.0 and pipes["first_wins_on"] == 1


def test_unfinished_runs_form_their_own_group_and_are_never_pooled(fb_domain):
    table = _table([([0, 1], [20, 20]), ([5, 5], [10, 10]), ([9, 9], [1, 1])])
    nets = [net("a", "cs", 0, fb_domain), net("b", "s", 0, fb_domain), net("c", "s", 1, fb_domain, met=False)]
    summary = seed_summary(table, nets, fb_domain, 0, 1000)
    assert set(summary) == {"cs", "s", "s-unfinished"} and summary["s"]["hits"]["per_seed"] == {0: 5.0}
    assert set(seed_tests(summary, fb_domain, 0, 1000)) == {"cs-s"}
    every = seed_summary(table, nets, fb_domain, 0, 1000, by_arch=True)  # the secondary analysis: all runs
    assert set(every) == {"cs", "s"} and every["s"]["hits"]["per_seed"] == {0: 5.0, 1: 9.0}
    assert every["s"]["hits"]["mean"] == 7.0


def test_a_report_without_comparable_groups_says_which_runs_it_lacks(fb_domain):
    from cskill.study.report import _episodes, _paper_view, _seed_tests

    # every run missed its rule (LL's seed 0 of CS and C): the paper's sections have nothing, and say why
    table = _table([([0, 1], [20, 20]), ([5, 5], [10, 10])])
    nets = [net("a", "cs", 0, fb_domain, met=False), net("b", "c", 0, fb_domain, met=False)]
    summary = seed_summary(table, nets, fb_domain, 0, 1000)
    st = {
        "groups": summary,
        "seed_tests": seed_tests(summary, fb_domain, 0, 1000),
        "paper_view": paper_view(table, nets, fb_domain),
        "episode_tests": compare_episodes(table, nets, fb_domain),
    }
    assert st["seed_tests"] == {} and st["paper_view"]["pairs"] == {} and st["episode_tests"] == {}
    r = StudyResults.from_dict({"domain": "fb", **st})
    for section in (_seed_tests(r.primary), _paper_view(r.primary), _episodes(r)):
        assert section[-1].endswith(
            "and no run here did (c-unfinished, cs-unfinished); the secondary analysis compares all runs."
        )
    # one architecture met it: the report names it and the others
    nets[0] = net("a", "cs", 0, fb_domain)
    summary = seed_summary(table, nets, fb_domain, 0, 1000)
    assert _seed_tests(StudyResults.from_dict({"domain": "fb", "groups": summary}).primary)[-1].endswith(
        "of two architectures; here only cs did (the others: c-unfinished)."
    )
    # all met, one architecture (or the secondary analysis's groups): two architectures are needed
    every = seed_summary(table, nets, fb_domain, 0, 1000, by_arch=True)
    assert _seed_tests(StudyResults.from_dict({"domain": "fb", "groups": {"cs": every["cs"]}}).primary)[-1] == (
        "None: a comparison needs two architectures; this study has cs."
    )


def test_the_seed_figure_draws_every_seed_of_every_group_with_its_mean(fb_domain):
    from cskill.study.figures import seed_plot

    table = _table([([1, 3], [20, 20]), ([5, 5], [10, 12]), ([9, 9], [1, 1]), ([0, 2], [24, 22])])
    nets = [
        net("a", "cs", 0, fb_domain),
        net("b", "s", 0, fb_domain),
        net("c", "s", 1, fb_domain, met=False),
        net("d", "cs", 1, fb_domain),
    ]
    groups = seed_summary(table, nets, fb_domain, 0, 1000)
    fig = seed_plot(StudyResults.from_dict({"domain": "fb", "groups": groups}).primary, fb_domain)
    hits = fig.axes[0]
    assert [t.get_text() for t in hits.get_xticklabels()] == ["cs\nmet", "s\nmet", "s\nmissed"]  # cs first
    dots = [sorted(c.get_offsets()[:, 1].tolist()) for c in hits.collections]
    assert dots == [[1.0, 2.0], [5.0], [9.0]]  # each seed's mean hits: cs seeds 0 and 1, s seed 0, s seed 1
    assert hits.collections[2].get_facecolors().size == 0 or hits.collections[2].get_facecolors()[0][3] == 0
    means = [line.get_ydata()[0] for line in hits.get_lines() if len(set(line.get_ydata())) == 1]
    assert means == [1.5, 5.0, 9.0]


def test_paper_view_chooses_by_validation_not_by_test_score(fb_domain):
    # seed 1 of cs is better on the test table, but seed 0 validated safe with more pipes: seed 0 is chosen
    table = _table([([3, 3], [20, 20]), ([0, 0], [25, 25]), ([5, 5], [10, 10])])
    nets = [
        net("a", "cs", 0, fb_domain, {"hits": 0.0, "pipes": 24.0}),
        net("b", "cs", 1, fb_domain, {"hits": 0.0, "pipes": 22.0}),
        net("c", "s", 0, fb_domain, {"hits": 0.0, "pipes": 23.0}),
    ]
    assert validation_choice(nets, fb_domain) == {"cs": 0, "s": 2}
    # seed 0 of cs missed its rule: the paper's grouping chooses seed 1, all runs still seed 0
    nets[0].summary = dataclasses.replace(nets[0].summary, rule_met=False, rule_met_at=None)
    assert validation_choice(nets, fb_domain) == {"cs": 1, "s": 2}
    assert validation_choice(nets, fb_domain, by_arch=True) == {"cs": 0, "s": 2}
    assert paper_view(table, nets, fb_domain, by_arch=True)["chosen"] == {"cs": "cs/seed0", "s": "s/seed0"}
    nets[0].summary = dataclasses.replace(nets[0].summary, rule_met=True, rule_met_at=3)
    pv = paper_view(table, nets, fb_domain)
    assert pv["chosen"] == {"cs": "cs/seed0", "s": "s/seed0"} and pv["pairs"]["cs-s"]["hits"]["mean_diff"] == -2.0


def test_pca_and_msd_against_a_hand_worked_example():
    # nominal run on the x axis at +-1, behaviour run at +-2 (same steps): joint PCA's PC1 is the x axis
    nominal = np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    general = 2 * nominal
    pg, pn = pca_project(general, nominal, k=1)
    np.testing.assert_allclose(np.abs(pg[:, 0]), 2.0)
    np.testing.assert_allclose(np.abs(pn[:, 0]), 1.0)
    ((m, s, sd),) = msd(general, nominal, k=1)
    assert m == pytest.approx(1.0) and s == pytest.approx(0.0, abs=1e-12)  # (2 - 1)^2 at every step
    assert sd == pytest.approx(1.0)  # signed differences +1 -1 +1 -1
    th = np.deg2rad(30)  # rotating both runs changes nothing: the measure lives in the principal components
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    ((m2, _, _),) = msd(general @ rot.T, nominal @ rot.T, k=1)
    assert m2 == pytest.approx(1.0)
    # differences +1 -1 +3 -3: MSD 5, std of squared differences 4, std of signed differences sqrt(5)
    g2 = np.array([[2.0, 0], [-2.0, 0], [4.0, 0], [-4.0, 0]])
    ((m3, s3, sd3),) = msd(g2, nominal, k=1)
    assert m3 == pytest.approx(5.0) and s3 == pytest.approx(4.0) and sd3 == pytest.approx(np.sqrt(5.0))
    assert sd3**2 <= m3 + 1e-12  # std^2 = MSD - mean^2 <= MSD, as every row of the paper's Table 3


COMMON = [
    "evolution.population=8",
    "domain.episodes_per_task=1",
    "workers=1",
    "log.progress=false",
    "validation_episodes=4",
]


def _sweep(path: Path, *extra):
    subprocess.run(
        [
            sys.executable,
            "train.py",
            "-m",
            "+domain=fb",
            "arch=cs,c,s",
            "seed=0,1",
            *COMMON,
            *extra,
            f"hydra.sweep.dir={path}",
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )


def _study(*args):
    return subprocess.run([sys.executable, "generalize.py", *args], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.e2e
def test_a_small_study_end_to_end(tmp_path):
    sweep = tmp_path / "sweep"
    _sweep(sweep, "evolution.generations=1", "domain.stop=[{objective:hits,op:'<=',value:1e9}]")  # rule met at 0
    out = tmp_path / "study"
    proc = _study(
        f"runs={sweep}/*",
        f"out={out}",
        "grid_steps=2",
        "episodes=1",
        "workers=1",
        "animate=false",
        "progress=false",
        "bootstrap=500",
        f"reference_cache={tmp_path / 'cache'}",
        f"episode_cache={tmp_path / 'episodes'}",
    )
    assert proc.returncode == 0, proc.stderr
    for name in (
        "episodes.npz",
        "report.md",
        "stats.json",
        "seeds.png",
        "distance.png",
        "differences.png",
        "map_hits.png",
        "map_pipes.png",
        "map_pipe_hits.png",
        "map_offscreen_steps.png",
        "trajectories.png",
        "references.png",
    ):
        assert (out / name).exists(), name
    assert not (out / "INCOMPLETE").exists()
    st = json.loads((out / "stats.json").read_text())
    assert st["episodes_per_network"] == 16 and len(st["networks"]) == 6 and st["protocols"] == ["paper"]
    assert set(st["seed_tests"]) == {"cs-s", "cs-c", "c-s"} and set(st["episode_tests"]) == {"cs-s", "cs-c", "c-s"}
    assert set(st["paper_view"]["chosen"]) == {"cs", "c", "s"}
    ref = st["references"]  # the planner and the heuristic on the same 16 episodes, cached for the next study
    assert set(ref["references"]) == {"planner", "heuristic"} and ref["feasible"]["of"] == 16
    assert ref["references"]["planner"]["mean"]["hits"] <= ref["references"]["heuristic"]["mean"]["hits"]
    assert len(list((tmp_path / "cache").glob("fb_*.npz"))) == 2
    table = np.load(out / "episodes.npz")
    assert len(table["f0"]) == 6 * 16
    first_cs = list(table["network_arch"]).index("cs")
    seed = int(table["network_seed"][first_cs])
    assert st["groups"]["cs"]["hits"]["per_seed"][str(seed)] == pytest.approx(
        table["f0"][table["network"] == first_cs].mean()
    )
    report = (out / "report.md").read_text()
    assert "Context-PC1" in report and "Skill-PC2" in report and "the paper's +-" in report
    assert "Seed-level comparisons" in report and "pipe_hits" in report
    # a 2-step grid is the generalization box's corners: every point on its edge, the outermost shell alone
    assert st["by_distance"]["points"] == {"inside": 0, "0-1/3 out": 0, "1/3-2/3 out": 0, "2/3-1 out": 16}
    assert "all_runs" not in st  # every run met its rule: the groups are the architectures
    assert st["by_distance"]["groups"]["cs"]["hits"]["2/3-1 out"]["mean"] == pytest.approx(
        np.mean(list(st["groups"]["cs"]["hits"]["per_seed"].values()))
    )
    assert "## Outside the training ranges (descriptive)" in report and "2/3-1 out (16 points)" in report
    share = st["by_distance"]["groups"]["cs"]["safe_share"]["all"]["per_seed"][str(seed)]
    assert share == pytest.approx(np.mean(table["f0"][table["network"] == first_cs] <= 0.01))  # FB: hits <= 0.01
    ea = EventAccumulator(str(out / "tb"), size_guidance={"images": 0})
    ea.Reload()
    assert {"study/differences", "study/map_hits", "study/trajectories"} <= set(ea.Tags()["images"])
    from cskill.evaluate import main as evaluate

    scored = evaluate([str(sweep / "fb_cs_seed0"), "--episodes", "2", "--workers", "1", "--param", "gravity=0.5"])
    assert set(scored[str(sweep / "fb_cs_seed0")]) == {"hits", "pipes", "pipe_hits", "offscreen_steps"}
    with pytest.raises(SystemExit, match="'gravity'"):  # outside the env's physical range: refused clearly
        evaluate([str(sweep / "fb_cs_seed0"), "--episodes", "1", "--workers", "1", "--param", "gravity=-1"])
    with pytest.raises(SystemExit, match="gravity = nan is not a finite number"):
        evaluate([str(sweep / "fb_cs_seed0"), "--episodes", "1", "--workers", "1", "--param", "gravity=nan"])
    with pytest.raises(SystemExit, match="unknown parameter 'wind'"):
        evaluate([str(sweep / "fb_cs_seed0"), "--workers", "1", "--param", "wind=1"])
    for bad in ("0", "-3"):
        with pytest.raises(SystemExit):
            evaluate([str(sweep / "fb_cs_seed0"), "--episodes", bad])
    missing = _study(f"runs=[{tmp_path}/nothing]", f"out={out}2")
    assert missing.returncode != 0 and "does not exist" in missing.stderr and not (tmp_path / "study2").exists()


@pytest.mark.e2e
def test_an_ablations_runs_are_their_own_groups_with_the_claim_and_the_paper_protocol_beside(tmp_path):
    """Runs of the paper protocol and of an ablation (``protocol=fair``) in one study: the ablation's groups are
    ARCH@fair, tested among themselves (the claim is read for them) and each against the paper's ARCH, on the
    same episodes; a run given twice, or a bad ablation name, is refused in one line."""
    rule = "domain.stop=[{objective:hits,op:'<=',value:1e9}]"  # met at generation 0
    _sweep(tmp_path / "paper", "evolution.generations=1", rule)
    _sweep(tmp_path / "fair", "evolution.generations=1", rule, "protocol=fair")
    out = tmp_path / "study"
    args = ["grid_steps=2", "episodes=1", "workers=1", "animate=false", "progress=false", "bootstrap=500"]
    args += ["references=false", "episode_cache=null"]
    proc = _study(f"runs={tmp_path}/paper/*", f"ablations={{fair: '{tmp_path}/fair/*'}}", f"out={out}", *args)
    assert proc.returncode == 0, proc.stderr
    st = json.loads((out / "stats.json").read_text())
    assert set(st["groups"]) == {"cs", "c", "s", "cs@fair", "c@fair", "s@fair"}
    assert sorted(st["protocols"]) == ["fair", "paper"]
    assert {"cs-c", "cs@fair-c@fair", "cs@fair-s@fair", "c@fair-s@fair", "cs@fair-cs", "c@fair-c", "s@fair-s"} <= set(
        st["seed_tests"]
    )
    pairs = {r["pair"] for r in st["claim"]["primary"]["rows"]}
    assert pairs == {"cs-c", "cs-s", "cs@fair-c@fair", "cs@fair-s@fair"}
    table = np.load(out / "episodes.npz")
    fair = [i for i, n in enumerate(st["networks"]) if "@fair/" in n]
    assert len(fair) == 6 and len(st["networks"]) == 12
    a, b = table["network"] == 0, table["network"] == fair[0]
    np.testing.assert_array_equal(table["seed"][a], table["seed"][b])  # the same episodes for both protocols
    assert "| cs@fair/seed0 | cs@fair |" in (out / "report.md").read_text()
    twice = _study(f"runs={tmp_path}/paper/*", f"ablations={{fair: '{tmp_path}/paper/*'}}", f"out={out}2", *args)
    assert twice.returncode != 0 and "both in runs= and in ablations=" in twice.stderr
    bad = _study(f"runs={tmp_path}/paper/*", f"ablations={{Fair-1: '{tmp_path}/fair/*'}}", f"out={out}3", *args)
    assert bad.returncode != 0 and "ablation name 'Fair-1'" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.e2e
def test_unfinished_runs_are_refused_unless_asked_for_and_an_interrupted_study_is_marked(tmp_path):
    sweep = tmp_path / "sweep"
    _sweep(sweep, "evolution.generations=1")  # the real rule is not met in one generation
    out = tmp_path / "study"
    refused = _study(f"runs={sweep}/*", f"out={out}", "grid_steps=2", "episodes=1", "workers=1", "episode_cache=null")
    assert refused.returncode != 0 and "did not meet their stopping rule" in refused.stderr
    assert "fb_cs_seed0" in refused.stderr and "include_unfinished=true" in refused.stderr and not out.exists()
    ok = _study(
        f"runs={sweep}/*",
        f"out={out}",
        "grid_steps=2",
        "episodes=1",
        "workers=1",
        "animate=false",
        "include_unfinished=true",
        "bootstrap=500",
        "progress=false",
        "episode_cache=null",
    )
    assert ok.returncode == 0, ok.stderr
    st = json.loads((out / "stats.json").read_text())
    assert set(st["groups"]) == {"cs-unfinished", "c-unfinished", "s-unfinished"} and st["seed_tests"] == {}
    assert set(st["all_runs"]["groups"]) == {"cs", "c", "s"}  # the secondary analysis counts every run
    report_md = (out / "report.md").read_text()
    assert "## Secondary analysis: all runs" in report_md
    # no run met its rule: the paper's view is empty, its all-runs version has every pair and their histograms
    assert st["paper_view"]["pairs"] == {} and not (out / "differences.png").exists()
    chosen = st["all_runs"]["paper_view"]["chosen"]  # by validation score among seeds 0 and 1
    assert set(chosen) == {"cs", "c", "s"} and all(chosen[a] in (f"{a}/seed0", f"{a}/seed1") for a in chosen)
    assert set(st["all_runs"]["paper_view"]["pairs"]) == {"cs-s", "cs-c", "c-s"}
    assert "### The paper's view, all runs (descriptive)" in report_md and (out / "differences_all_runs.png").exists()
    # Ctrl-C mid-evaluation: a message, no traceback, and the output marked incomplete
    slow = tmp_path / "slow"
    # SIGINT restored to its default in the child: a suite started in the background by a non-interactive shell
    # (nohup make test &) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler
    proc = subprocess.Popen(
        [
            sys.executable,
            "generalize.py",
            f"runs={sweep}/*",
            f"out={slow}",
            "workers=1",
            "include_unfinished=true",
            f"episode_cache={tmp_path / 'episodes'}",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 300
    while not (slow / "INCOMPLETE").exists() or not list((tmp_path / "episodes").glob("*.npz")):
        # the event: the study is under way, one network's episodes stored and the others still to play
        assert proc.poll() is None and time.time() < deadline, "the study never got under way"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    # generous: the signal waits for the batch in native code to return, which took over 240 s on a loaded machine
    _, err = proc.communicate(timeout=600)
    assert proc.returncode != 0 and "interrupted" in err and "Traceback" not in err
    assert (slow / "INCOMPLETE").exists() and not (slow / "stats.json").exists()


def test_references_on_a_sub_grid_are_compared_on_those_points_only(ll_domain, tmp_path):
    """LL's references play a coarser grid inside the study's: 8 of 27 points here, the networks' numbers in the
    references section over the same 8, the floor's own scores those of its hook on exactly those episodes."""
    from cskill.config import StudyConfig, load_domain
    from cskill.domain import Domain
    from cskill.study import pipeline
    from cskill.study.references import subset
    from envs.lunar_lander.reference import heuristic_reference

    cfg_d = load_domain("ll")
    cfg_d.references = {"heuristic": "envs.lunar_lander.reference:heuristic_reference"}
    cfg_d.reference_grid_steps = 2
    domain = Domain(cfg_d)
    genome = np.random.default_rng(0).normal(size=count_params("s", domain.n_obs, domain.n_act)).astype(np.float32)
    nets = [net("a", "s", 0, domain, genome=genome)]
    cfg = StudyConfig(
        runs=[],
        out=str(tmp_path),
        grid_steps=3,
        episodes=1,
        bootstrap=200,
        animate=False,
        behaviour=False,
        progress=False,
        reference_cache=str(tmp_path / "cache"),
        episode_cache=None,
    )
    tasks = study_tasks(domain, cfg.seed, 3, 1)
    st = pipeline.run(nets, domain, tasks, LocalEvaluator(domain), tmp_path / "study", cfg)
    assert st["references"]["grid_points"] == {"played": 8, "of": 27, "steps_per_axis": 2}
    idx = subset(tasks, 2)
    floor = heuristic_reference(tasks.names, tasks.params[idx, 0], tasks.seeds[idx, 0], workers=1)
    assert st["references"]["references"]["heuristic"]["mean"]["reward"] == pytest.approx(floor["return"].mean())
    table = np.load(tmp_path / "study" / "episodes.npz")
    on = np.isin(table["task"], idx)
    better = (table["f0"][on] > floor["return"]).mean()  # one episode per point: the point's mean is the episode
    assert st["references"]["better_than_floor"]["s"]["reward"] == pytest.approx(better)
    assert "The references played 8 of the 27 grid points" in (tmp_path / "study" / "report.md").read_text()


def test_family_adjustments_are_holms_and_benjamini_hochbergs():
    """Hand-computed: p = (0.01, 0.04, 0.03, 0.005). Holm: sorted 0.005x4, 0.01x3, 0.03x2, 0.04x1, each at least
    the one before; BH: p x 4 / rank from the largest down, each at most the one after. BH also equals scipy's."""
    from scipy.stats import false_discovery_control

    from cskill.study.families import benjamini_hochberg, holm

    p = [0.01, 0.04, 0.03, 0.005]
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert benjamini_hochberg(p) == pytest.approx([0.02, 0.04, 0.04, 0.02])
    r = list(np.random.default_rng(3).uniform(size=25))
    np.testing.assert_allclose(benjamini_hochberg(r), false_discovery_control(np.array(r)))


def test_the_advantage_bound_is_welchs_one_sided_95_percent_bound():
    """CS (first) against an ablation, a minimised objective: advantage = other's mean - CS's mean; the bound adds
    t(0.95, Welch's df) standard errors (scipy's Welch t-test gives the same df through its confidence interval)."""
    from scipy import stats as sps

    from cskill.study.families import advantage_bound

    cs, other = {"0": 10.0, "1": 12.0, "2": 14.0}, {"0": 11.0, "1": 15.0, "2": 19.0, "3": 15.0}
    got = advantage_bound(cs, other, "min")
    res = sps.ttest_ind(list(other.values()), list(cs.values()), equal_var=False, alternative="less")
    high = res.confidence_interval(0.95).high  # the one-sided 95 % upper bound on mean(other) - mean(cs)
    assert got["advantage"] == pytest.approx(15.0 - 12.0)
    assert got["advantage_bound95"] == pytest.approx(high)
    assert got["bound_share"] == pytest.approx(high / 15.0)
    assert advantage_bound(cs, other, "max")["advantage"] == pytest.approx(-3.0)
