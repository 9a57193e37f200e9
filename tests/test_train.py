"""train.py end to end: real Hydra runs, TensorBoard events, config errors, checkpoints and resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cskill.trainer import load_network

ROOT = Path(__file__).resolve().parent.parent
TINY = ["evolution.population=8", "domain.episodes_per_task=1", "workers=1", "log.progress=false",
        "log.pareto_image_every=1", "log.checkpoint_every=1"]


def train(*args, check=True, **kw):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "train.py", *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=600, **kw)
    if check and proc.returncode != 0:
        raise AssertionError(f"train.py failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def test_run_writes_everything_and_tensorboard_has_the_tags(tmp_path):
    run = tmp_path / "run"
    train("+domain=fb", "arch=s", "seed=3", "evolution.generations=3", *TINY, f"hydra.run.dir={run}")
    for name in ("config.yaml", "checkpoint.pkl", "final/network.pt", "final/population.npz",
                 "final/pareto.npz", "final/summary.json", "tables/gen_00002.npz"):
        assert (run / name).exists(), name
    summary = json.loads((run / "final/summary.json").read_text())
    assert summary["arch"] == "s" and summary["seed"] == 3 and summary["generations"] == 3
    pop = np.load(run / "final/population.npz")
    assert pop["X"].shape == (8, 287)
    table = np.load(run / "tables/gen_00001.npz")
    assert len(table["f0"]) == 16 * 4  # parents + offspring, 4 tasks x 1 episode
    assert set(table["role"].tolist()) == {0, 1}
    ea = EventAccumulator(str(run / "tb"), size_guidance={"images": 0, "scalars": 0})
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"train/hits_best", "train/hits_median", "train/pipes_best", "train/pipes_median",
            "train/hypervolume", "train/n_safe", "time/generation_s", "time/rollout_steps_per_s"} <= tags
    hits_best = [e.value for e in ea.Scalars("train/hits_best")]
    assert len(hits_best) == 3 and [e.step for e in ea.Scalars("train/hits_best")] == [0, 1, 2]
    # the logged best equals the best mean of the survivors, recomputed from the saved population
    assert hits_best[-1] == pytest.approx(pop["scores"][:, 0].min())
    assert "pareto/population" in ea.Tags()["images"]
    assert any("config" in t for t in ea.Tags()["tensors"])
    net = load_network(run / "final/network.pt")
    assert sum(p.numel() for p in net.parameters()) == 287
    blob = torch.load(run / "final/network.pt", weights_only=False)
    assert set(blob["scores"]) == {"hits", "pipes"}


def test_misspelt_key_and_wrong_type_are_refused():
    bad = train("+domain=fb", "evolution.generatoins=5", check=False)
    assert bad.returncode != 0 and "generatoins" in bad.stderr
    bad = train("+domain=fb", "evolution.population=many", check=False)
    assert bad.returncode != 0 and "population" in bad.stderr


def test_no_domain_lists_the_domains():
    out = train(check=False)
    assert out.returncode != 0 and "Available domains: fb" in out.stderr and "+domain=" in out.stderr


def test_multirun_seed_sweep_makes_one_directory_per_job(tmp_path):
    train("-m", "+domain=fb", "arch=s,c", "seed=0,1", "evolution.generations=1", *TINY,
          f"hydra.sweep.dir={tmp_path}")
    dirs = sorted(p.name for p in tmp_path.iterdir() if (p / "final/summary.json").exists())
    assert dirs == ["fb_c_seed0", "fb_c_seed1", "fb_s_seed0", "fb_s_seed1"]


def test_sigkill_and_resume_equals_an_uninterrupted_run(tmp_path):
    args = ["+domain=fb", "arch=c", "seed=5", "evolution.generations=5", *TINY]
    train(*args, f"hydra.run.dir={tmp_path / 'whole'}")
    cut = tmp_path / "cut"
    cmd = [sys.executable, "train.py", *args, f"hydra.run.dir={cut}"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (cut / "tables" / "gen_00002.npz").exists() and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cut / "final").exists()  # really killed mid-run
    train(*args, f"hydra.run.dir={cut}")
    a, b = np.load(tmp_path / "whole/final/population.npz"), np.load(cut / "final/population.npz")
    np.testing.assert_array_equal(a["X"], b["X"])
    np.testing.assert_array_equal(a["scores"], b["scores"])
    # SIGTERM: the finished generations are checkpointed (even between checkpoint_every), then resumed
    term = tmp_path / "term"
    slow = [*args[:-1], "log.checkpoint_every=100", f"hydra.run.dir={term}"]
    proc = subprocess.Popen([sys.executable, "train.py", *slow], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    while not (term / "tables" / "gen_00001.npz").exists() and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted: checkpoint of generation" in err
    assert (term / "checkpoint.pkl").exists() and not (term / "final").exists()
    train(*slow)
    np.testing.assert_array_equal(a["X"], np.load(term / "final/population.npz")["X"])


def test_corrupt_or_mismatched_checkpoint_is_refused_and_kept(tmp_path):
    run = tmp_path / "run"
    args = ["+domain=fb", "arch=s", "evolution.generations=1", *TINY, f"hydra.run.dir={run}"]
    train(*args)
    ckpt = run / "checkpoint.pkl"
    other = train("+domain=fb", "arch=s", "seed=9", "evolution.generations=1", *TINY, f"hydra.run.dir={run}",
                  check=False)
    assert other.returncode != 0 and "other settings" in other.stderr and "seed" in other.stderr
    data = bytearray(ckpt.read_bytes())
    data[-10] ^= 0xFF
    ckpt.write_bytes(bytes(data))
    out = train(*args, check=False)
    assert out.returncode != 0 and "corrupt" in out.stderr
    assert ckpt.read_bytes() == bytes(data)


def test_lunar_lander_trains_through_the_same_core(tmp_path):
    run = tmp_path / "ll"
    train("+domain=ll", "evolution.generations=2", *TINY, f"hydra.run.dir={run}")
    summary = json.loads((run / "final/summary.json").read_text())
    assert set(summary["final"]) == {"reward", "landing_time"}
    table = np.load(run / "tables/gen_00001.npz")
    assert len(table["f0"]) == 16 * 3 and (table["f1"] == table["length"]).all()
    assert (table["length"] < 1001).all() and len(set(table["length"].tolist())) > 1  # variable-length episodes
    ea = EventAccumulator(str(run / "tb"))
    ea.Reload()
    assert {"train/reward_best", "train/landing_time_best", "train/hypervolume"} <= set(ea.Tags()["scalars"])


def test_cskill_has_no_domain_specific_code():
    for path in (ROOT / "cskill").glob("*.py"):
        text = path.read_text().lower()
        for word in ("lunar", "flappy", "box2d", "pymunk"):
            assert word not in text, f"{path.name} mentions {word!r}"


def test_stopping_rule_ends_the_run_and_a_rerun_does_not_continue(tmp_path):
    run = tmp_path / "run"
    args = ["+domain=fb", "arch=s", "evolution.generations=6", *TINY, f"hydra.run.dir={run}",
            "domain.stop=[{objective:hits,op:'<=',value:1e9}]"]  # met by anyone after one generation
    train(*args)
    assert json.loads((run / "final/summary.json").read_text())["generations"] == 1
    train(*args)
    summary = json.loads((run / "final/summary.json").read_text())
    assert summary["generations"] == 1 and summary["stopped_by_rule"]
    assert sorted(p.name for p in (run / "tables").iterdir()) == ["gen_00000.npz"]
