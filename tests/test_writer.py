"""The writer that keeps a run's files one generation behind: order, errors, and a run's files unchanged by it."""

from __future__ import annotations

import functools
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import cskill.trainer as trainer_module
from cskill.config import TrainConfig, load_domain
from cskill.writer import Writer


def test_writes_run_in_order_on_one_other_thread():
    writer, done, threads = Writer(), [], set()

    def write(i):
        time.sleep(0.01 if i % 2 else 0.0)  # slow and fast writes interleaved: still first in, first out
        done.append(i)
        threads.add(threading.current_thread().name)

    for i in range(20):
        writer.submit(write, i)
    writer.flush()
    assert done == list(range(20))
    assert len(threads) == 1 and threading.current_thread().name not in threads
    writer.close()


def test_a_failed_write_raises_in_the_caller_and_nothing_after_it_is_written():
    writer, done = Writer(), []

    def fail():
        raise OSError("No space left on device")

    writer.submit(done.append, 1)
    writer.submit(fail)
    writer.submit(done.append, 2)  # queued behind the failure: skipped
    with pytest.raises(OSError, match="No space left"):
        writer.flush()
    assert done == [1]
    writer.close()


def test_the_error_comes_back_at_the_next_hand_over():
    writer = Writer()
    writer.submit(lambda: 1 / 0)
    deadline = time.time() + 10
    with pytest.raises(ZeroDivisionError):
        while time.time() < deadline:
            writer.submit(lambda: None)
            time.sleep(0.01)
    writer.close()


def test_inline_writer_writes_at_once():
    done = []
    writer = Writer(background=False)
    writer.submit(done.append, 1)
    assert done == [1]
    writer.close()


def _run(tmp_path: Path, background: bool, monkeypatch) -> Path:
    monkeypatch.setattr(trainer_module, "Writer", functools.partial(Writer, background=background))
    cfg = TrainConfig(domain=load_domain("fb"), workers=1, validation_episodes=4)
    cfg.evolution.population, cfg.domain.episodes_per_task = 8, 1
    cfg.evolution.generations, cfg.stop_early, cfg.log.progress = 4, False, False
    cfg.log.pareto_image_every, cfg.log.checkpoint_every = 1, 2
    run = tmp_path / ("behind" if background else "inline")
    trainer_module.Trainer(cfg, run).run()
    return run


def test_a_runs_files_are_the_same_written_behind_or_at_once(tmp_path, monkeypatch):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    behind, inline = _run(tmp_path, True, monkeypatch), _run(tmp_path, False, monkeypatch)
    names = sorted(p.name for p in (inline / "tables").glob("gen_*.npz"))
    assert names == [f"gen_{g:05d}.npz" for g in range(4)]
    assert sorted(p.name for p in (behind / "tables").glob("gen_*.npz")) == names
    for name in names:
        a, b = np.load(inline / "tables" / name), np.load(behind / "tables" / name)
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key])
    a, b = np.load(inline / "final/population.npz"), np.load(behind / "final/population.npz")
    np.testing.assert_array_equal(a["X"], b["X"])
    events = []
    for run in (inline, behind):
        acc = EventAccumulator(str(run / "tb"), size_guidance={"scalars": 0, "images": 0})
        acc.Reload()
        scalars = {  # the timings differ; every other scalar is the same, value and step
            t: [(e.step, e.value) for e in acc.Scalars(t)] for t in acc.Tags()["scalars"] if not t.startswith("time/")
        }
        events.append((scalars, [e.step for e in acc.Images("pareto/population")]))
    assert events[0] == events[1]
    assert events[0][1] == [0, 1, 2, 3]  # a Pareto figure per generation, written from the writer's thread
    train = {t: v for t, v in events[0][0].items() if t.startswith("train/")}
    assert train and all([step for step, _ in v] == [0, 1, 2, 3] for v in train.values())
