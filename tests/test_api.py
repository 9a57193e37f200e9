"""The public API (cskill.train, generalize, score, load_network): the commands' work from Python, real runs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

import cskill
from cskill.config import ConfigError
from cskill.network_file import read_network

SMALL = (
    "evolution.generations=2",
    "evolution.population=8",
    "workers=1",
    "validation_episodes=4",
    "log.progress=false",
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "fb"
    return out, cskill.train("fb", "seed=3", *SMALL, out=out)


def test_train_writes_the_commands_run_and_returns_its_summary(run):
    out, summary = run
    assert summary.to_dict() == json.loads((out / "final" / "summary.json").read_text())
    assert json.loads((out / "final" / "summary.json").read_text())["kind"] == "evolution"
    assert summary.seed == 3 and summary.arch == "cs" and summary.generations == 2
    assert sorted(p.name for p in (out / "tables").glob("gen_*.npz")) == ["gen_00000.npz", "gen_00001.npz"]
    assert "seed: 3" in (out / "config.yaml").read_text()


def test_train_gives_what_the_command_gives_for_the_same_settings(run, tmp_path):
    """The same seed and settings through train.py: the same per-generation tables, bit for bit."""
    out, _ = run
    root = cskill.api.__file__.rsplit("/cskill/", 1)[0]
    cmd = [sys.executable, "train.py", "+domain=fb", "seed=3", *SMALL, f"hydra.run.dir={tmp_path / 'cli'}"]
    subprocess.run(cmd, cwd=root, check=True, capture_output=True)
    for name in ("gen_00000.npz", "gen_00001.npz"):
        a, b = np.load(out / "tables" / name), np.load(tmp_path / "cli" / "tables" / name)
        assert a.files == b.files and all(np.array_equal(a[k], b[k]) for k in a.files), name


def test_load_network_reads_the_final_network_as_its_genome_says(run):
    out, _ = run
    net = cskill.load_network(out)
    assert isinstance(net, torch.nn.Module)
    assert cskill.load_network(out / "final" / "network.pt").state_dict().keys() == net.state_dict().keys()
    genome = read_network(out / "final" / "network.pt").genome
    assert sum(p.numel() for p in net.parameters()) == len(genome)


def test_score_and_generalize_run_on_the_run(run, tmp_path):
    out, _ = run
    scores = cskill.score([out], episodes=4, params={"gravity": 0.6}, workers=1)
    assert list(scores) == [str(out)] and set(scores[str(out)]) >= {"hits", "pipes"}
    assert scores == cskill.score([out], episodes=4, params={"gravity": 0.6}, workers=1)  # seeded episodes
    result = cskill.generalize(
        [out], "grid_steps=2", "episodes=1", "include_unfinished=true", "workers=1", "progress=false", out=tmp_path
    )
    assert result["headline"] and (tmp_path / "report.md").exists()
    assert json.loads((tmp_path / "stats.json").read_text())["episodes_per_network"] == result["episodes_per_network"]


def test_a_bad_setting_is_a_config_error_before_anything_is_written(tmp_path):
    with pytest.raises(ConfigError, match="did you mean evolution.generations"):
        cskill.train("fb", "evolution.generatoins=2", out=tmp_path / "a")
    with pytest.raises(ConfigError, match="unknown domain 'nope'; available: .*fb"):
        cskill.train("nope", out=tmp_path / "b")
    with pytest.raises(ConfigError, match="arch"):
        cskill.train("fb", "arch=xyz", out=tmp_path / "c")
    with pytest.raises(ConfigError):
        cskill.score([tmp_path / "missing"], episodes=2)
    assert list(tmp_path.iterdir()) == []


def test_importing_cskill_loads_nothing_heavy():
    code = "import sys, cskill; print(sorted(m for m in ('torch', 'hydra', 'numpy', 'pymoo') if m in sys.modules))"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]"
    assert sorted(cskill.__all__) == ["generalize", "load_network", "score", "train"]


def test_a_callers_own_hydra_is_left_as_it_was(tmp_path):
    """A caller that holds Hydra's global instance (its own app, its own config directory) gets it back."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from cskill.api import _compose
    from cskill.config import TrainConfig

    (tmp_path / "mine.yaml").write_text("answer: 42\n")
    with initialize_config_dir(config_dir=str(tmp_path), version_base="1.3"):
        cfg, _ = _compose("train", ["+domain=fb", "seed=3"], TrainConfig)
        assert cfg.seed == 3 and cfg.domain.name == "fb"
        assert GlobalHydra.instance().is_initialized()
        assert compose(config_name="mine").answer == 42  # the caller's search path, not the package's
    assert not GlobalHydra.instance().is_initialized()
