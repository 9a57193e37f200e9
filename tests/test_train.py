"""train.py end to end (marked e2e): real Hydra runs, TensorBoard events, protocols, checkpoints, resume, locks."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cskill.network_file import load_network
from cskill.summary import RunSummary

pytestmark = pytest.mark.e2e
ROOT = Path(__file__).resolve().parent.parent
TINY = [
    "evolution.population=8",
    "domain.episodes_per_task=1",
    "workers=1",
    "log.pareto_image_every=1",
    "log.checkpoint_every=1",
    "validation_episodes=4",
]


def train(*args, check=True, **kw):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "train.py", *args], cwd=ROOT, capture_output=True, text=True, env=env, timeout=600, **kw
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"train.py failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_run_writes_everything_and_tensorboard_has_the_tags(tmp_path):
    run = tmp_path / "run"
    out = train("+domain=fb", "arch=s", "seed=3", "evolution.generations=3", *TINY, f"hydra.run.dir={run}")
    assert f"run directory: {run}" in out.stdout and "\r" not in out.stdout + out.stderr  # plain lines in a file
    for name in (
        "config.yaml",
        ".hydra/config.yaml",
        ".hydra/overrides.yaml",
        "checkpoint.npz",
        "final/network.pt",
        "final/population.npz",
        "final/pareto.npz",
        "final/summary.json",
        "final/curve.csv",
        "tables/gen_00002.npz",
    ):
        assert (run / name).exists(), name
    summary = RunSummary.read(run / "final/summary.json")
    assert (summary.arch, summary.seed, summary.generations, summary.protocol) == ("s", 3, 3, "paper")
    assert summary.rule_met is False and summary.rule_met_at is None and summary.rule_recheck is None
    # the operators as DEAP applies them (the spec's settings), read off the run's own pymoo objects
    assert summary.operators == {
        "crossover": {"name": "SBX", "prob": 0.9, "prob_var": 0.5, "eta": 20.0, "prob_exch": 1.0, "prob_bin": 0.5},
        "mutation": {"name": "PM", "prob": 1.0, "prob_var": 1.0 / 287, "eta": 20.0},
    }
    assert summary.validation["episodes"] == 4 and set(summary.validation["scores"]) == {
        "hits",
        "pipes",
        "pipe_hits",
        "offscreen_steps",
    }
    pop = np.load(run / "final/population.npz")
    assert pop["X"].shape == (8, 287)
    table = np.load(run / "tables/gen_00001.npz")
    assert len(table["f0"]) == 8 * 4 and set(table["role"].tolist()) == {1}  # paper: offspring only
    assert str(table["protocol"]) == "paper" and str(table["sampling"]) == "per_episode"
    ea = EventAccumulator(str(run / "tb"), size_guidance={"images": 0, "scalars": 0})
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {
        "train/hits_best",
        "train/hits_median",
        "train/pipes_best",
        "eval/hits_best",
        "train/hypervolume",
        "train/n_safe",
        "time/generation_s",
        "time/rollout_steps_per_s",
    } <= tags
    hits_best = [e.value for e in ea.Scalars("train/hits_best")]
    assert len(hits_best) == 3 and [e.step for e in ea.Scalars("train/hits_best")] == [0, 1, 2]
    assert hits_best[-1] == pytest.approx(pop["scores"][:, 0].min())  # the population's best, as saved
    assert "pareto/population" in ea.Tags()["images"]
    assert any("protocol" in t for t in ea.Tags()["tensors"])
    curve = (run / "final/curve.csv").read_text().splitlines()
    assert curve[0].startswith("generation,train_hits_best") and len(curve) == 4
    net = load_network(run / "final/network.pt")
    assert sum(p.numel() for p in net.parameters()) == 287


def test_fair_protocol_replays_parents(tmp_path):
    run = tmp_path / "fair"
    train("+domain=fb", "arch=s", "protocol=fair", "evolution.generations=2", *TINY, f"hydra.run.dir={run}")
    table = np.load(run / "tables/gen_00001.npz")
    assert len(table["f0"]) == 16 * 4 and set(table["role"].tolist()) == {0, 1}
    assert json.loads((run / "final/summary.json").read_text())["protocol"] == "fair"
    other = train(
        "+domain=fb", "arch=s", "protocol=paper", "evolution.generations=3", *TINY, f"hydra.run.dir={run}", check=False
    )
    assert other.returncode != 0 and "protocol" in other.stderr  # a resumed run refuses a changed protocol


def test_config_errors_name_the_key_and_make_no_directory(tmp_path):
    bad = train("+domain=fb", "evolution.generatoins=5", check=False)
    assert bad.returncode != 0 and "generatoins" in bad.stderr
    bad = train("+domain=fb", "evolution.population=many", check=False)
    assert bad.returncode != 0 and "population" in bad.stderr
    bad = train("+domain=fb", "arch=big", check=False)
    assert bad.returncode != 0 and "cs, c, s, s_large" in bad.stderr and "schema" not in bad.stderr
    bad = train("+domain=nope", check=False)
    assert bad.returncode != 0 and bad.stderr.strip().splitlines() == [
        "error: +domain=nope: unknown domain 'nope'; available: cartpole, drive, fb, ll, llc, pendulum "
        "(or the path of a domain file, +domain=path/to/NAME.yaml)"
    ]
    run = tmp_path / "never"
    for arg, key in [
        ("evolution.generations=0", "evolution.generations=0"),
        ("log.checkpoint_every=0", "log.checkpoint_every=0"),
        ("evolution.population=7", "evolution.population=7"),
    ]:
        out = train("+domain=fb", arg, f"hydra.run.dir={run}", check=False)
        assert out.returncode != 0 and key in out.stderr and "Traceback" not in out.stderr
        assert not run.exists()


def test_no_domain_lists_the_domains():
    out = train(check=False)
    assert out.returncode != 0 and "Available domains: cartpole, drive, fb, ll, llc, pendulum" in out.stderr
    assert "+domain=path/to/NAME.yaml" in out.stderr and "+domain=fb" in out.stderr


def test_multirun_seed_sweep_makes_one_directory_per_job(tmp_path):
    train("-m", "+domain=fb", "arch=s,c", "seed=0,1", "evolution.generations=1", *TINY, f"hydra.sweep.dir={tmp_path}")
    dirs = sorted(p.name for p in tmp_path.iterdir() if (p / "final/summary.json").exists())
    assert dirs == ["fb_c_seed0", "fb_c_seed1", "fb_s_seed0", "fb_s_seed1"]


def _wait_for(path: Path, proc, deadline: float) -> None:
    while not path.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert path.exists(), f"{path} never appeared"


def test_one_writer_per_run_directory_and_the_lock_dies_with_its_holder(tmp_path):
    run = tmp_path / "run"
    args = ["+domain=fb", "arch=s", *TINY, f"hydra.run.dir={run}"]
    proc = subprocess.Popen(
        [sys.executable, "train.py", *args, "evolution.generations=100000"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for(run / "tables" / "gen_00001.npz", proc, time.time() + 300)
        second = train(*args, "evolution.generations=100000", check=False)  # while the first is alive
        assert second.returncode != 0 and "in use by another running process" in second.stderr
        assert f"pid {proc.pid}" in second.stderr
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    train(*args, "evolution.generations=2")  # the lock did not outlive its holder: resumes, then finishes
    assert (run / "final" / "summary.json").exists()


def test_sigkill_and_resume_equals_an_uninterrupted_run(tmp_path):
    args = ["+domain=fb", "arch=c", "seed=5", "evolution.generations=5", *TINY]
    train(*args, f"hydra.run.dir={tmp_path / 'whole'}")
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [sys.executable, "train.py", *args, f"hydra.run.dir={cut}"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    _wait_for(cut / "tables" / "gen_00002.npz", proc, deadline)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cut / "final").exists()  # really killed mid-run
    (cut / ".checkpoint.npz.99999.deadbeef.tmp").write_bytes(b"half")  # as a kill mid-write leaves
    train(*args, f"hydra.run.dir={cut}")
    a, b = np.load(tmp_path / "whole/final/population.npz"), np.load(cut / "final/population.npz")
    np.testing.assert_array_equal(a["X"], b["X"])
    np.testing.assert_array_equal(a["scores"], b["scores"])
    assert not list(cut.glob(".*.tmp"))
    # SIGTERM: the finished generations are checkpointed (even between checkpoint_every), then resumed
    term = tmp_path / "term"
    slow = [*args[:-1], "log.checkpoint_every=100", "validation_episodes=4", f"hydra.run.dir={term}"]
    proc = subprocess.Popen(
        [sys.executable, "train.py", *slow], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    _wait_for(term / "tables" / "gen_00001.npz", proc, deadline)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted: checkpoint of generation" in err
    assert (term / "checkpoint.npz").exists() and not (term / "final").exists()
    kept = int(err.split("interrupted: checkpoint of generation ")[1].split()[0])  # every table it counts is there
    assert kept >= 1 and all((term / "tables" / f"gen_{g:05d}.npz").exists() for g in range(kept))  # from 0
    train(*slow)
    np.testing.assert_array_equal(a["X"], np.load(term / "final/population.npz")["X"])


def test_corrupt_or_mismatched_checkpoint_is_refused_and_the_directory_left_as_it_was(tmp_path):
    run = tmp_path / "run"
    args = ["+domain=fb", "arch=s", "evolution.generations=1", *TINY, f"hydra.run.dir={run}"]
    train(*args)
    before = snapshot(run)
    other = train(
        "+domain=fb", "arch=s", "seed=9", "evolution.generations=1", *TINY, f"hydra.run.dir={run}", check=False
    )
    assert other.returncode != 0 and "other settings" in other.stderr and "seed" in other.stderr
    assert snapshot(run) == before  # .hydra/ and config.yaml untouched by the refused resume
    ckpt = run / "checkpoint.npz"
    data = bytearray(ckpt.read_bytes())
    data[-10] ^= 0xFF
    ckpt.write_bytes(bytes(data))
    out = train(*args, check=False)
    assert out.returncode != 0 and "corrupt" in out.stderr
    assert ckpt.read_bytes() == bytes(data)


def test_lunar_lander_trains_through_the_same_core(tmp_path):
    run = tmp_path / "ll"
    train("+domain=ll", "evolution.generations=2", *TINY, f"hydra.run.dir={run}")
    summary = RunSummary.read(run / "final/summary.json")
    assert set(summary.final) == {"reward", "landing_time"} and summary.validation["episodes"] == 6
    table = np.load(run / "tables/gen_00001.npz")
    assert len(table["f0"]) == 8 * 3 and (table["f1"] == table["length"]).all()
    assert (table["length"] <= 1000).all() and len(set(table["length"].tolist())) > 1  # variable-length episodes


def test_stopping_rule_ends_the_run_records_when_and_a_rerun_does_not_continue(tmp_path):
    run = tmp_path / "run"
    args = [
        "+domain=fb",
        "arch=s",
        "evolution.generations=6",
        *TINY,
        f"hydra.run.dir={run}",
        "domain.stop=[{objective:hits,op:'<=',value:1e9}]",
    ]  # met by anyone in generation 0
    out = train(*args)
    assert "stopping rule met at generation 0" in out.stdout
    summary = RunSummary.read(run / "final/summary.json")
    assert (summary.generations, summary.rule_met, summary.rule_met_at) == (1, True, 0)
    # the luck of the rule: the individual that met it, on 5 fresh sets of training episodes (a rule anyone meets)
    recheck = summary.rule_recheck
    assert (recheck["sets"], recheck["met"], recheck["share"]) == (5, 5, 1.0)
    assert len({s["scores"]["hits"] for s in recheck["per_set"]}) > 1  # fresh episodes: other scores each time
    train(*args)
    summary = RunSummary.read(run / "final/summary.json")
    assert summary.generations == 1 and summary.stopped_by_rule
    assert sorted(p.name for p in (run / "tables").iterdir()) == ["gen_00000.npz"]


def test_a_real_generation_plays_the_papers_tasks(tmp_path):
    run = tmp_path / "paper"
    train(
        "+domain=fb",
        "arch=s",
        "evolution.generations=1",
        "evolution.population=8",
        "workers=1",
        "validation_episodes=4",
        f"hydra.run.dir={run}",
    )
    t = np.load(run / "tables/gen_00000.npz")
    names, nominal = ["flap", "fwd", "gravity", "drag"], {"flap": -12.0, "fwd": 5.0, "gravity": 1.0, "drag": 1.0}
    train_range = {"flap": (-14.4, -9.6), "fwd": (4.0, 6.0), "gravity": (0.8, 1.2), "drag": (0.8, 1.2)}
    assert len(t["f0"]) == 8 * 4 * 5
    first = t["individual"] == 0
    seeds_by_task = {}
    for task, name in enumerate(names):  # task k varies parameter k, a fresh value in each of its 5 episodes
        rows = first & (t["task"] == task)
        values = t[name][rows]
        lo, hi = train_range[name]
        assert len(np.unique(values)) == 5 and ((values >= lo) & (values <= hi)).all()
        for other in names:
            if other != name:
                assert (t[other][rows] == nominal[other]).all()
        seeds_by_task[task] = t["seed"][rows].tolist()
    assert len({tuple(s) for s in seeds_by_task.values()}) == 1 and len(set(seeds_by_task[0])) == 5  # shared seeds
    for p in range(1, 8):  # every individual on the same episodes
        mine = t["individual"] == p
        for col in ["task", "episode", "seed", *names]:
            np.testing.assert_array_equal(t[col][mine], t[col][first])


def test_a_sweeps_resume_hint_is_true(tmp_path):
    """A sweep's directory holds its launch time: each run names the command that resumes it, and that command
    does resume it (the second launch finds the first one's checkpoints)."""
    import re
    import shutil

    args = ["-m", "+domain=fb", "arch=s", "seed=0", *TINY, "evolution.generations=1"]
    first = train(*args).stdout
    hint = re.search(r"run the same command with (hydra\.sweep\.dir=\S+) to resume this sweep", first)
    assert hint, first
    try:
        again = train(*args, hint.group(1)).stdout
        assert "resuming at generation 1" in again, again
    finally:
        shutil.rmtree(ROOT / hint.group(1).split("=", 1)[1], ignore_errors=True)
