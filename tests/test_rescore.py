"""tools/rescore_population.py replays a finished run's final population on the run's own validation episodes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import rescore_population  # noqa: E402


@pytest.mark.e2e
def test_the_final_network_row_reproduces_the_run_s_validation_and_every_row_keeps_its_recorded_score(tmp_path):
    run = tmp_path / "run"
    subprocess.run([sys.executable, "train.py", "+domain=fb", "arch=cs", "seed=3", "evolution.population=8",
                    "evolution.generations=3", "domain.episodes_per_task=1", "workers=1", "log.progress=false",
                    "validation_episodes=4", f"hydra.run.dir={run}"], cwd=ROOT, check=True, capture_output=True)
    out = tmp_path / "rescored.json"
    rescore_population.main([str(run), "--json", str(out)])
    (r,) = json.loads(out.read_text())
    summary = json.loads((run / "final" / "summary.json").read_text())
    pop = np.load(run / "final" / "population.npz")
    assert r["population"] == len(pop["X"]) == 8 and r["arch"] == "cs" and r["seed"] == 3
    assert r["episodes"] == summary["validation"]["episodes"]
    for j, name in enumerate(("hits", "pipes")):
        o = r["objectives"][name]
        # the trainer validated the final network on these episodes with its own evaluator: the same numbers
        assert o["final"]["fresh"] == pytest.approx(summary["validation"]["scores"][name]["mean"], abs=1e-9)
        assert o["final"]["recorded"] == pytest.approx(summary["final"][name])
        recorded = pop["scores"][:, j]
        best = recorded.min() if o["sense"] == "min" else recorded.max()
        assert o["best_recorded"]["recorded"] == pytest.approx(best)
        assert o["recorded_median"] == pytest.approx(np.median(recorded))


def test_a_directory_without_a_final_population_is_refused_with_its_name(tmp_path):
    with pytest.raises(SystemExit, match="population.npz not found"):
        rescore_population.main([str(tmp_path)])
