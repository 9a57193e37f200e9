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
    subprocess.run(
        [
            sys.executable,
            "train.py",
            "+domain=fb",
            "arch=cs",
            "seed=3",
            "evolution.population=8",
            "evolution.generations=3",
            "domain.episodes_per_task=1",
            "workers=1",
            "log.progress=false",
            "validation_episodes=4",
            f"hydra.run.dir={run}",
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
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
    # --merge: another run's row already in the table stays as it was, this run's row is replaced, not doubled,
    # and the rows come in the order of their run paths (as a full rescore of sorted runs writes them)
    other = dict(r, run=str(tmp_path / "a_run_before"), seed=99)
    out.write_text(json.dumps([r, other]))
    md = tmp_path / "rescored.md"
    rescore_population.main([str(run), "--merge", "--json", str(out), "--md", str(md)])
    assert json.loads(out.read_text()) == [other, r]
    assert md.read_text().count("| cs seed 3 | hits") == 1 and "| cs seed 99 | hits" in md.read_text()
    assert "protocol=fair" not in md.read_text()  # a paper run's recorded scores are its birth scores


def test_a_fair_run_s_table_says_its_recorded_scores_are_the_last_generation_s(tmp_path):
    run = tmp_path / "fair"
    subprocess.run(
        [sys.executable, "train.py", "+domain=fb", "arch=s", "seed=1", "protocol=fair", "evolution.population=8",
         "evolution.generations=2", "domain.episodes_per_task=1", "workers=1", "log.progress=false",
         "validation_episodes=2", f"hydra.run.dir={run}"],
        cwd=ROOT, check=True, capture_output=True,
    )  # fmt: skip
    md = tmp_path / "rescored.md"
    rescore_population.main([str(run), "--md", str(md)])
    assert "With `protocol=fair`" in md.read_text() and "| s seed 1 | hits" in md.read_text()


def test_a_directory_without_a_final_population_is_refused_with_its_name(tmp_path):
    with pytest.raises(SystemExit, match="population.npz not found"):
        rescore_population.main([str(tmp_path)])


def test_a_clone_of_the_final_network_does_not_stand_in_for_it():
    """A child identical to its parent is the same genome with another recorded score: the final network is the
    copy whose recorded scores the trainer chose, wherever it sits among its copies."""
    X = np.array([[1.0, 2.0], [0.5, 0.5], [1.0, 2.0], [3.0, 1.0]], dtype=np.float32)
    recorded = np.array([[42.27, 99.9], [10.0, 50.0], [74.0, 138.9], [0.0, 60.0]])
    assert rescore_population.final_row(X, recorded, np.array([1.0, 2.0], np.float32), [74.0, 138.9]) == (2, 2)
    assert rescore_population.final_row(X, recorded, np.array([3.0, 1.0], np.float32), [0.0, 60.0]) == (3, 1)
    with pytest.raises(ValueError, match="not in the final population"):
        rescore_population.final_row(X, recorded, np.array([9.0, 9.0], np.float32), [0.0, 0.0])
    with pytest.raises(ValueError, match="recorded scores"):  # the genome is there, but no copy has those scores
        rescore_population.final_row(X, recorded, np.array([1.0, 2.0], np.float32), [74.0, 99.9])


@pytest.mark.parametrize("domain", ["fb_superseded", "ll"])
def test_the_committed_rescored_final_rows_are_the_trainer_s_final_networks(domain):
    """Each committed rescored.json names, as its final network, the copy whose recorded scores are summary.json's
    final scores and whose fresh scores are its validation scores."""
    path = ROOT / "results" / domain / "rescored.json"
    assert path.exists(), f"{path} is missing: rebuild it with make_results.rescore({domain!r})"
    results = json.loads(path.read_text())
    assert results
    for r in results:
        summary = json.loads((ROOT / r["run"] / "summary.json").read_text())
        for name, o in r["objectives"].items():
            assert o["final"]["recorded"] == pytest.approx(summary["final"][name], abs=1e-6), (r["run"], name)
            assert o["final"]["fresh"] == pytest.approx(summary["validation"]["scores"][name]["mean"], abs=0.01)
        assert 1 <= r["final_copies"] and r["distinct_genomes"] <= r["population"]
