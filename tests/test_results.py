"""The committed studies in results/ are what `make results` computes from the committed networks."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import make_results  # noqa: E402

COMMITTED = sorted({p.relative_to(ROOT / "results").parts[0]
                    for p in (ROOT / "results").glob("*/study_small/**/stats.json")})


@pytest.mark.e2e
@pytest.mark.parametrize("domain", COMMITTED)
def test_committed_small_study_is_reproduced(domain, tmp_path):
    out = tmp_path / "study_small"
    make_results.study(domain, out, make_results.SMALL, tmp_path / "cache")
    committed = sorted((ROOT / "results" / domain / "study_small").rglob("stats.json"))
    assert committed
    for path in committed:
        mine = out / path.relative_to(ROOT / "results" / domain / "study_small")
        assert make_results.stable(json.loads(mine.read_text())) == make_results.stable(json.loads(path.read_text())), \
            f"{path} is not what make results computes from the committed networks; run make results"


def test_there_are_committed_studies_to_check():
    assert {"drive", "fb"} <= set(COMMITTED)  # LL joins when its sweep finishes


RESCORED = sorted(p.parent.name for p in (ROOT / "results").glob("*/rescored.json"))


@pytest.mark.e2e
@pytest.mark.parametrize("domain", [d for d in RESCORED if d == "fb"])  # one FB run: 13 s; an LL run takes a minute
def test_a_committed_rescored_population_is_reproduced(domain):
    import rescore_population
    first = json.loads((ROOT / "results" / domain / "rescored.json").read_text())[0]
    mine = rescore_population.rescore(ROOT / first["run"])
    assert json.loads(json.dumps(mine)) == first, "run make results: rescored.json is not what the tool computes"
