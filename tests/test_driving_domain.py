"""The driving domain in the framework: two-track tasks, summed costs, the memory rule, selection, a tiny run."""

import copy

import numpy as np
import pytest
import torch

import envs  # noqa: F401
from cskill.config import MemoryReset, Sampling, Selection, load_domain
from cskill.domain import Domain, TaskSet
from cskill.evaluation import Genomes, rollout
from cskill.networks import count_params
from cskill.summary import RunSummary
from tests.helpers import plain_episodes


@pytest.fixture(scope="module")
def drive():
    return Domain(load_domain("drive"))


def test_training_tasks_are_the_papers(drive):
    """2 parameters x 6 values = 12 tasks; each value is driven on A then A_rev with the same physics and seed."""
    tasks = drive.training_tasks(np.random.default_rng(0), Sampling.per_episode)
    assert tasks.params.shape == (12, 2, 2) and tasks.seeds.shape == (12, 2)
    assert (tasks.options["track"] == np.array(["A", "A_rev"])).all()
    np.testing.assert_array_equal(tasks.params[:, 0], tasks.params[:, 1])
    np.testing.assert_array_equal(tasks.seeds[:, 0], tasks.seeds[:, 1])
    for t in range(12):
        j = t // 6  # tasks 0-5 vary alpha, 6-11 beta; the other stays nominal
        assert 0.85 <= tasks.params[t, 0, j] <= 1.15 and tasks.params[t, 0, 1 - j] == 1.0
    assert len(set(tasks.params[:6, 0, 0])) == 6  # six different values


def _plain(domain, genome, arch, tasks: TaskSet, per_episode_memory: bool):
    """(f0, f1) of each play by plain loops (single env, one module), memory carried or zeroed per play."""
    return np.array([(r["f0"], r["f1"]) for r in plain_episodes(domain, genome, arch, tasks, per_episode_memory)])


@pytest.mark.parametrize("memory", [MemoryReset.task, MemoryReset.episode])
def test_engine_equals_plain_loop_and_sums_the_two_tracks(drive, memory):
    cfg = copy.deepcopy(drive.cfg)
    cfg.memory_reset = memory
    dom = Domain(cfg)
    full = dom.training_tasks(np.random.default_rng(1))
    tasks = TaskSet(
        full.names, full.params[[0, 7]], full.seeds[[0, 7]], {k: v[[0, 7]] for k, v in full.options.items()}
    )
    torch.manual_seed(0)
    g = (0.5 * torch.randn(2, count_params("c", 5, 2))).numpy()
    table = rollout(dom, Genomes("c", g), tasks)
    told_apart = False
    for p in range(2):
        ref = _plain(dom, g[p], "c", tasks, memory is MemoryReset.episode)
        other = _plain(dom, g[p], "c", tasks, memory is not MemoryReset.episode)
        m = table["individual"] == p
        mine = np.stack([table["f0"][m], table["f1"][m]], 1)
        # float32 network math (fused vs module) drifts the continuous throttle a little over 600 steps
        np.testing.assert_allclose(mine, ref, rtol=1e-4)
        told_apart |= bool((np.abs(mine - other) > 1e-2 * np.abs(other)).any())
        assert table["track"][m].tolist() == ["A", "A_rev", "A", "A_rev"]
    assert told_apart  # the other memory rule gives clearly different costs: the engine used this one
    scores = dom.scores(table, 2)
    for p in range(2):  # the score is the mean over tasks of the two tracks' sum
        m = table["individual"] == p
        assert scores[p, 0] == pytest.approx(table["f0"][m].reshape(2, 2).sum(1).mean())


def test_memory_rule_matters_for_context_networks(drive):
    full = drive.training_tasks(np.random.default_rng(1))
    tasks = TaskSet(full.names, full.params[:1], full.seeds[:1], {k: v[:1] for k, v in full.options.items()})
    torch.manual_seed(3)
    gs = (0.5 * torch.randn(4, count_params("c", 5, 2))).numpy()
    differs = [
        not np.allclose(_plain(drive, g, "c", tasks, True)[1], _plain(drive, g, "c", tasks, False)[1]) for g in gs
    ]
    assert any(differs)  # the A_rev play sees the memory left by A unless it is zeroed


def test_selection_rules(drive):
    scores = np.array([[100.0, 10.0], [50.0, 40.0], [10.0, 200.0]])
    cfg = copy.deepcopy(drive.cfg)
    cfg.selection = Selection.weighted_squares
    assert Domain(cfg).select_final(scores) == 1  # 2500 + 3200 beats 10000 + 200 and 100 + 80000
    assert drive.select_final(scores) == 1  # scaled to [0, 1]: (0.44, 0.16) is nearest the origin


def test_domain_sets_its_population_and_refuses_unknown_keys():
    from omegaconf import OmegaConf

    from cskill.checks import check_train, resolve_train
    from cskill.config import ConfigError, TrainConfig, typed

    cfg = typed(TrainConfig, {"domain": OmegaConf.to_container(OmegaConf.structured(load_domain("drive")))})
    assert resolve_train(cfg).evolution.population == 48
    assert cfg.evolution.population == 96  # resolving copies: the config it was given is unchanged
    cfg.domain.evolution = {"populaton": 10}
    with pytest.raises(ConfigError, match="populaton"):
        check_train(cfg)


@pytest.mark.e2e
def test_a_tiny_driving_run_resumes_and_enters_a_two_track_study(tmp_path):
    """train.py +domain=drive: population 48 from the domain, a resume, then the study on A and on B."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    sweep = tmp_path / "sweep"
    common = [
        "log.progress=false",
        "workers=1",
        "validation_episodes=12",
        "domain.stop=[{objective:path_cost,op:'<=',value:1e9}]",
    ]  # met at once: finished runs

    def train(*extra):
        return subprocess.run(
            [
                sys.executable,
                "train.py",
                "-m",
                "+domain=drive",
                "arch=cs,s",
                "seed=0",
                *common,
                *extra,
                f"hydra.sweep.dir={sweep}",
            ],
            cwd=root,
            capture_output=True,
            text=True,
        )

    assert train("evolution.generations=1").returncode == 0
    done = train("evolution.generations=2", "stop_early=false")  # resumes both runs from generation 1
    assert done.returncode == 0, done.stderr
    assert "resuming at generation 1" in done.stdout
    summary = RunSummary.read(sweep / "drive_cs_seed0" / "final" / "summary.json")
    assert summary.generations == 2 and summary.validation["episodes"] == 24  # 12 draws x 2 tracks
    curve = (sweep / "drive_cs_seed0" / "final" / "curve.csv").read_text().splitlines()
    assert len(curve) == 3
    import yaml

    assert yaml.safe_load((sweep / "drive_cs_seed0" / "config.yaml").read_text())["evolution"]["population"] == 48
    out = tmp_path / "study"
    proc = subprocess.run(
        [
            sys.executable,
            "generalize.py",
            f"runs={sweep}/*",
            f"out={out}",
            "grid_steps=3",
            "workers=1",
            "animate=false",
            "progress=false",
            "bootstrap=200",
            f"episode_cache={tmp_path / 'episodes'}",
        ],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    for track in ("A", "B"):
        st = json.loads((out / track / "stats.json").read_text())
        assert st["episodes_per_network"] == 9 and len(st["networks"]) == 2
        table = np.load(out / track / "episodes.npz")
        assert set(table["track"].tolist()) == {track}
        assert (out / track / "map_path_cost.png").exists() and not (out / track / "INCOMPLETE").exists()
    index = (out / "report.md").read_text()
    assert "A/report.md" in index and "B/report.md" in index
    a, b = (np.load(out / t / "episodes.npz") for t in ("A", "B"))
    assert not np.array_equal(a["f0"], b["f0"])  # the same networks on another track
