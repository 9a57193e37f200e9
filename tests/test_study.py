"""The generalization study: the grid, paired episodes, statistics and PCA/MSD by hand, end to end."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cskill.behaviour import msd, pca_project
from cskill.config import load_domain_cfg
from cskill.domain import Domain
from cskill.report import markdown
from cskill.networks import count_params
from cskill.study import (Network, arch_summary, compare, evaluate_networks, grid_points, network_scores,
                          paired, study_tasks, wilcoxon)

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("name,size,steps", [("fb", 10**4, 10), ("ll", 8000, 20)])
def test_grid_covers_the_generalization_box_with_all_parameters_varied(name, size, steps):
    domain = Domain(load_domain_cfg(name))
    pts = grid_points(domain)
    assert pts.shape == (size, len(domain.names))
    for j, pname in enumerate(domain.names):
        lo, hi = domain.cfg["parameters"][pname]["general"]
        assert pts[:, j].min() == lo and pts[:, j].max() == hi and len(np.unique(pts[:, j])) == steps
    assert len(np.unique(pts, axis=0)) == size
    tasks = study_tasks(domain, seed=1)
    assert tasks.seeds.shape == (size, 3)  # 3 episodes per grid point: FB 3e4, LL 24e3 per network
    np.testing.assert_array_equal(tasks.seeds, study_tasks(domain, seed=1).seeds)
    assert not np.array_equal(tasks.seeds, study_tasks(domain, seed=2).seeds)


def test_every_network_meets_exactly_the_same_episodes(fb_domain):
    rng = np.random.default_rng(0)
    nets = [Network(f"r{i}", arch, 0, rng.normal(size=count_params(arch, 6, 2)).astype(np.float32), fb_domain.cfg)
            for i, arch in enumerate(["cs", "s", "cs"])]
    tasks = study_tasks(fb_domain, seed=3, steps=2, episodes=2)
    table = evaluate_networks(nets, fb_domain, tasks, workers=1)
    cols = [np.stack([table[k][table["network"] == i] for k in ("task", "episode", "seed", "flap", "drag")])
            for i in range(3)]
    np.testing.assert_array_equal(cols[0], cols[1])
    np.testing.assert_array_equal(cols[0], cols[2])
    assert len(table["f0"]) == 3 * 16 * 2


def test_wilcoxon_against_hand_computed_values():
    st = wilcoxon(np.array([1.0, 2.0, -3.0, 4.0, 5.0, 0.0]))
    # zero dropped; |d| ranks 1..5; W+ = 1+2+4+5 = 12, W- = 3; effect (12-3)/15
    assert (st["n"], st["n_nonzero"], st["W_plus"], st["W_minus"]) == (6, 5, 12.0, 3.0)
    assert st["effect"] == pytest.approx(0.6)
    # exact two-sided p: subsets of {1..5} with rank sum <= 3 are 5 of 32 -> 2 * 5/32
    assert st["p"] == pytest.approx(10 / 32)
    assert st["median_diff"] == 1.5 and st["mean_diff"] == pytest.approx(9 / 6)
    assert wilcoxon(np.zeros(4))["p"] == 1.0


def _table(values):
    """A fixed table: networks x (task, episode) with f0/f1 given per network."""
    rows = {k: [] for k in ("network", "task", "episode", "f0", "f1")}
    for n, (f0, f1) in enumerate(values):
        for t, (a, b) in enumerate(zip(f0, f1)):
            for k, v in zip(rows, (n, t, 0, a, b)):
                rows[k].append(v)
    return {k: np.array(v, dtype=float if k.startswith("f") else int) for k, v in rows.items()}


def test_pairing_scores_and_comparison_on_a_small_table(fb_domain):
    cs = ([0, 0, 1, 0, 2, 0, 0, 1], [20, 21, 19, 22, 18, 20, 21, 20])
    s = ([5, 3, 4, 6, 2, 8, 1, 9], [10, 12, 9, 8, 15, 7, 11, 6])
    table = _table([cs, s])
    np.testing.assert_array_equal(paired(table, 0, 1, "f0"), np.subtract(cs[0], s[0]))
    np.testing.assert_allclose(network_scores(table, 2), [[0.5, 20.125], [4.75, 9.75]])
    nets = [Network("a", "cs", 0, None, {}), Network("b", "s", 0, None, {})]
    res = compare(table, nets, fb_domain)
    assert set(res) == {"cs-s"}
    hits, pipes = res["cs-s"]["hits"], res["cs-s"]["pipes"]
    # hits differences -5 -3 -3 -6 0 -8 -1 -8: the zero is dropped, all others negative -> effect -1
    assert hits["pooled"]["n_nonzero"] == 7 and hits["pooled"]["W_plus"] == 0.0
    assert hits["pooled"]["effect"] == -1.0 and hits["pooled"]["median_diff"] == -4.0
    assert pipes["pooled"]["effect"] == 1.0
    assert pipes["pooled"]["W_minus"] == 0.0 and pipes["first_wins_on"] == 1 and pipes["first_wins_most"]
    summary = arch_summary(table, nets, fb_domain)
    assert summary["cs"]["pipes"]["mean"] == pytest.approx(20.125) and summary["cs"]["pipes"]["std"] == 0.0
    page = markdown(fb_domain, nets, res, summary, 8, 1.0, None, [])
    assert "| cs-s | hits | -4.000 |" in page
    alone = markdown(fb_domain, nets[:1], compare(table, nets[:1], fb_domain), summary, 8, 1.0, None, [])
    assert "one architecture" in alone and "| cs-s |" not in alone


def test_pca_and_msd_against_a_hand_worked_example():
    # nominal run on the x axis at +-1, behaviour run at +-2 (same steps): joint PCA's PC1 is the x axis
    nominal = np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    general = 2 * nominal
    pg, pn = pca_project(general, nominal, k=1)
    np.testing.assert_allclose(np.abs(pg[:, 0]), 2.0)
    np.testing.assert_allclose(np.abs(pn[:, 0]), 1.0)
    (m, s), = msd(general, nominal, k=1)
    assert m == pytest.approx(1.0) and s == pytest.approx(0.0, abs=1e-12)  # (2 - 1)^2 at every step
    # rotating both runs changes nothing: the measure lives in the principal components
    th = np.deg2rad(30)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    (m2, _), = msd(general @ rot.T, nominal @ rot.T, k=1)
    assert m2 == pytest.approx(1.0)
    # differences 1 and 3 on alternate steps: MSD 5, std of squared differences 4
    g2 = np.array([[2.0, 0], [-2.0, 0], [4.0, 0], [-4.0, 0]])
    (m3, s3), = msd(g2, nominal, k=1)
    assert m3 == pytest.approx(5.0) and s3 == pytest.approx(4.0)


def test_a_small_study_end_to_end(tmp_path):
    sweep = tmp_path / "sweep"
    common = ["evolution.generations=1", "evolution.population=8", "domain.episodes_per_task=1", "workers=1",
              "log.progress=false"]
    subprocess.run([sys.executable, "train.py", "-m", "+domain=fb", "arch=cs,c,s", "seed=0", *common,
                    f"hydra.sweep.dir={sweep}"], cwd=ROOT, check=True, capture_output=True)
    out = tmp_path / "study"
    proc = subprocess.run([sys.executable, "generalize.py", f"runs={sweep}/*", f"out={out}", "grid_steps=2",
                           "episodes=1", "workers=1", "animate=false", "progress=false"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for name in ("episodes.npz", "report.md", "stats.json", "differences.png", "map_hits.png",
                 "map_pipes.png", "trajectories.png"):
        assert (out / name).exists(), name
    stats = json.loads((out / "stats.json").read_text())
    assert stats["episodes_per_network"] == 16 and len(stats["networks"]) == 3
    assert set(stats["comparison"]) == {"cs-s", "cs-c", "c-s"}
    table = np.load(out / "episodes.npz")
    assert len(table["f0"]) == 3 * 16
    scores = network_scores({k: table[k] for k in ("network", "f0", "f1")}, 3)
    arch_of = list(table["network_arch"])
    assert stats["architectures"]["cs"]["hits"]["mean"] == pytest.approx(scores[arch_of.index("cs"), 0])
    report = (out / "report.md").read_text()
    assert "Context-PC1" in report and "Skill-PC2" in report and "cs-s" in report
    ea = EventAccumulator(str(out / "tb"), size_guidance={"images": 0})
    ea.Reload()
    assert {"study/differences", "study/map_hits", "study/trajectories"} <= set(ea.Tags()["images"])
    from cskill.evaluate import main as evaluate

    scored = evaluate([str(sweep / "fb_cs_seed0"), "--episodes", "2", "--workers", "1", "--param", "gravity=0.5"])
    assert set(scored[str(sweep / "fb_cs_seed0")]) == {"hits", "pipes"}
    with pytest.raises(SystemExit, match="'gravity'"):  # outside the env's physical range: refused clearly
        evaluate([str(sweep / "fb_cs_seed0"), "--episodes", "1", "--workers", "1", "--param", "gravity=-1"])
    with pytest.raises(SystemExit, match="unknown parameter 'wind'"):
        evaluate([str(sweep / "fb_cs_seed0"), "--workers", "1", "--param", "wind=1"])
    bad = subprocess.run([sys.executable, "generalize.py", f"runs=[{tmp_path}/nothing]", f"out={out}2"],
                         cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode != 0 and "does not exist" in bad.stderr
