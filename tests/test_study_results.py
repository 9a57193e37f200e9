"""A study's stats.json read as typed records (cskill.study.results), against the file itself."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cskill.study.results import StudyResults

ROOT = Path(__file__).resolve().parent.parent
STUDIES = sorted((ROOT / "results").glob("**/study*/**/stats.json"))


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: str(p.relative_to(ROOT / "results")))
def test_every_committed_study_reads_as_the_file_says(path):
    raw, st = json.loads(path.read_text()), StudyResults.read(path.parent)
    assert st.domain == raw["domain"] and set(st.primary.groups) == set(raw["groups"])
    for g, per in raw["groups"].items():
        for ob, s in per.items():
            got = st.primary.groups[g][ob]
            assert (got.mean, got.per_seed, got.seeds) == (s["mean"], s["per_seed"], len(s["per_seed"]))
    for pair, per in raw.get("seed_tests", {}).items():
        for ob, t in per.items():
            got = st.primary.seed_tests[pair][ob]
            assert (got.mean_diff, got.perm_p, got.ci95) == (t.get("mean_diff"), t.get("perm_p"), t.get("ci95"))
    assert (st.secondary is None) == ("groups" not in raw.get("all_runs", {}))
    assert st.all_runs is (st.secondary or st.primary)
    for name, c in raw.get("claim", {}).items():
        rows = st.claim[name].rows
        assert st.claim[name].tests == c.get("tests") and len(rows) == len(c["rows"])
        for r, want in zip(rows, c["rows"]):
            assert (r.pair, r.objective, r.verdict, r.perm_p, r.holm_p) == (
                want["pair"],
                want["objective"],
                want["verdict"],
                want.get("perm_p"),
                want.get("holm_p"),
            )
            assert r.testable == (want["verdict"] != "not testable" and "mean_diff" in want)


def test_a_bound_and_a_detectable_difference_print_as_the_report_prints_them():
    from cskill.study.results import ClaimRow

    row = {"pair": "cs-c", "objective": "hits", "sense": "min", "verdict": "not reproduced", "seeds": [5, 5]}
    assert ClaimRow(**row).bound_text == "n/a"
    assert ClaimRow(**row, advantage_bound95=80.46, bound_share=0.5).bound_text == "80.5 (50 %)"
    assert ClaimRow(**row, advantage_bound95=-3.0).bound_text == "-3"  # no share when the other's mean is 0
    assert ClaimRow(**row, detectable_80=1.234).detectable_text == "1.23"
    assert ClaimRow(**row, pooled_sd=2.0).detectable_text.startswith("none (no p below 0.05")
    assert ClaimRow(**row).detectable_text == "n/a"


def test_a_file_that_is_not_a_studys_results_is_named(tmp_path):
    (tmp_path / "stats.json").write_text(json.dumps({"domain": "fb"}))
    with pytest.raises(ValueError, match=f"{tmp_path / 'stats.json'} is not a study's results"):
        StudyResults.read(tmp_path)
    (tmp_path / "stats.json").write_text("[")
    with pytest.raises(ValueError, match="is not a readable study result"):
        StudyResults.read(tmp_path)


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: str(p.relative_to(ROOT / "results")))
def test_the_report_renders_from_the_typed_results_as_committed(path):
    """Every section of a committed report.md is what the renderers write from its stats.json read as typed
    records. The claim table is left out where a row's power is infinite: the file stores that as null."""
    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.study import report

    st, text = StudyResults.read(path), path.with_name("report.md").read_text()
    domain = Domain(load_domain(st.domain))
    sections = [
        report._groups(st.primary, domain),
        report._seed_tests(st.primary),
        report._all_runs(st, domain),
        report._paper_view(st.primary),
        report._episodes(st),
        report._distance(st.by_distance, domain),
        report._references(st.references, domain),
    ]
    if all(r.detectable_80 is not None or r.pooled_sd is None for c in st.claim.values() for r in c.rows):
        sections.append(report.claim_lines(st))
    for lines in sections:
        assert "\n".join(lines) in text
    assert sum(len(s) for s in sections) > 20


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda st, g, o, p: st["groups"][g][o].update(per_seed=[1, 2]), r"groups\.G\.O: per_seed=\[1, 2\] must be"),
        (lambda st, g, o, p: st["groups"][g][o].update(mean="1.0"), r"groups\.G\.O: mean=\"1\.0\" must be float"),
        (lambda st, g, o, p: st["seed_tests"][p][o].update(perm_p=True), r"seed_tests\.P\.O: perm_p=true must be"),
        (lambda st, g, o, p: st["claim"]["primary"]["rows"][0].pop("verdict"), r"claim\.primary\.rows\[0\]: verdict"),
        (lambda st, g, o, p: st["claim"]["primary"].update(rows={}), r"claim\.primary: rows=\{\} must be"),
        (lambda st, g, o, p: st.update(groups=[]), r"is not a study's results"),
    ],
)
def test_a_received_studys_results_are_refused_field_by_field(tmp_path, edit, message):
    """A stats.json that travelled: each record's fields are checked before a table reads them."""
    st = json.loads((ROOT / "results" / "pendulum" / "study_small" / "stats.json").read_text())
    g, p = next(iter(st["groups"])), next(iter(st["seed_tests"]))
    o = next(iter(st["groups"][g]))
    StudyResults.from_dict(st)  # as it is, it reads
    edit(st, g, o, p)
    (tmp_path / "stats.json").write_text(json.dumps(st))
    with pytest.raises(ValueError, match=message.replace("G", g).replace("O", o).replace("P", p)):
        StudyResults.read(tmp_path)
