"""The committed studies in results/ are what `make results` computes from the committed networks."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import make_results  # noqa: E402

COMMITTED = sorted(
    {p.relative_to(ROOT / "results").parts[0] for p in (ROOT / "results").glob("*/study_small/**/stats.json")}
)


@pytest.mark.e2e
@pytest.mark.parametrize("domain", COMMITTED)
def test_committed_small_study_is_reproduced(domain, tmp_path):
    out = tmp_path / "study_small"
    make_results.study(domain, out, make_results.SMALL, tmp_path / "cache")
    committed = sorted((ROOT / "results" / domain / "study_small").rglob("stats.json"))
    assert committed
    for path in committed:
        mine = out / path.relative_to(ROOT / "results" / domain / "study_small")
        ours = make_results.stable(json.loads(mine.read_text()))
        theirs = make_results.stable(json.loads(path.read_text()))
        # Floats are compared to their last bits' rounding across CPUs, not bit for bit: seen between two machines,
        # driving's S episode costs differed by 1e-14 relative (float64 sums in another order) and Table 3's
        # projections, float32 PCA, by up to 2.5e-3 on driving's ill-conditioned context PCs (1e-7 on FB).
        # Table 3 is descriptive and compared to 1 %; every other float to 1e-9, integers and text exactly.
        assert same(ours.pop("behaviour", None), theirs.pop("behaviour", None), rel=1e-2), (
            f"{path}: Table 3 (behaviour) is not what make results computes from the committed networks"
        )
        assert same(ours, theirs, rel=1e-9), (
            f"{path} is not what make results computes from the committed networks; run make results"
        )


def same(a, b, rel: float) -> bool:
    """Equal structure and values, floats to ``rel`` (rounding across CPUs), everything else exactly."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == pytest.approx(b, rel=rel, abs=1e-12, nan_ok=True)
    return type(a) is type(b) and a == b


def test_the_comparison_forgives_rounding_across_cpus_and_nothing_else():
    row = {"rows": [["x", "y", 0.1986558884382248, 2.0e-9]], "n": 3}
    assert same(row, {"rows": [["x", "y", 0.19865593314170837, 2.005e-9]], "n": 3}, rel=1e-2)  # seen: Table 3
    assert not same(row, {"rows": [["x", "y", 0.21, 2.0e-9]], "n": 3}, rel=1e-2)  # 6 % relative: a real change
    assert same({"mean": 629.9514953292423}, {"mean": 629.951495329243}, rel=1e-9)  # seen: a driving cost
    assert not same({"mean": 629.9514953292423}, {"mean": 629.9515}, rel=1e-9)
    assert not same(row, {"rows": [["x", "z", 0.1986558884382248, 2.0e-9]], "n": 3}, rel=1e-2)
    assert not same(row, {"rows": [["x", "y", 0.1986558884382248, 2.0e-9]], "n": 4}, rel=1e-2)
    assert not same(row, {"rows": [["x", "y", 0.1986558884382248]], "n": 3}, rel=1e-2)


def test_there_are_committed_studies_to_check():
    assert {"drive_superseded", "fb_superseded", "ll"} <= set(COMMITTED)


RESCORED = sorted(p.parent.name for p in (ROOT / "results").glob("*/rescored.json"))


@pytest.mark.e2e
# one FB run: 13 s; an LL run takes a minute
@pytest.mark.parametrize("domain", [d for d in RESCORED if d.startswith("fb")])
def test_a_committed_rescored_population_is_reproduced(domain):
    import rescore_population

    first = json.loads((ROOT / "results" / domain / "rescored.json").read_text())[0]
    mine = rescore_population.rescore(ROOT / first["run"])
    assert json.loads(json.dumps(mine)) == first, "run make results: rescored.json is not what the tool computes"


def test_the_reports_run_tables_are_generated_from_the_committed_runs():
    import collect_results

    report = ROOT / "results" / "README.md"
    assert "<!-- generated: rows ll -->" in report.read_text()
    assert collect_results.readme(report) == report.read_text(), (
        "results/README.md's tables differ from the committed runs: python tools/collect_results.py --readme "
        "results/README.md"
    )


def test_the_claim_and_ablation_tables_are_read_off_a_studys_stats(tmp_path):
    """results/README.md's claim and ablation blocks: each verdict with its seeds, difference, p and power (a
    power JSON wrote as null because no p below 0.05 exists is said so), group names with '-' and '@' split
    right."""
    import collect_results

    row = {"objective": "hits", "sense": "min", "seeds": [6, 6], "verdict": "not reproduced"}
    st = {
        "claim": {
            "primary": {
                "rows": [
                    {**row, "pair": "cs@public-c@public", "mean_diff": -51.6, "perm_p": 0.32, "pooled_sd": 80.0,
                     "detectable_80": 152.49, "holm_p": 0.64, "bh_q": 0.32, "advantage_bound95": 80.5,
                     "bound_share": 0.5},
                    {**row, "pair": "ppo-cs-ppo-s", "seeds": [2, 2], "mean_diff": 1.0, "perm_p": 1.0, "pooled_sd": 3.0,
                     "detectable_80": None},
                ],
                "tests": 2,
            }
        },
        "domain": "fb",
        "groups": {
            "cs@public": {"hits": {"mean": 1.5, "per_seed": {"0": 1, "1": 2}}},
            "cs": {"hits": {"mean": 3.0, "per_seed": {"0": 3}}},
        },
        "seed_tests": {"cs@public-cs": {"hits": {"mean_diff": -2.0, "ci95": [-3.0, -1.0], "perm_p": 0.5}}},
    }  # fmt: skip
    (tmp_path / "stats.json").write_text(json.dumps(st))
    claim = collect_results.block("claim", tmp_path)
    assert claim[2] == (
        "| primary (2) | cs@public vs c@public | hits (min) | **not reproduced** | 6 vs 6 | -51.60 | 0.32 | 0.64 | "
        "0.32 | 80.5 (50 %) | 152.49 |"
    )
    assert claim[3].startswith("| primary (2) | ppo-cs vs ppo-s |") and "none (no p below 0.05" in claim[3]
    ablations = collect_results.block("ablations", tmp_path)
    # public: the paper protocol's own runs at generation 250, compared paired by the seed they share (one: "0")
    assert ablations[2] == "| cs@public vs cs | hits | 2 vs 1 | -2.00 [-3.00, -1.00] | 0.5 | n/a, p = n/a (1 pairs) |"


def test_the_baselines_table_is_read_off_a_studys_stats(tmp_path):
    """results/README.md's baselines block: each approach's mean per objective (the best in bold by the
    objective's sense), the safety share, and CS's tests against a baseline with both two-sided permutation p.
    Hand-computed: CS seeds (1, 2, 3) vs the baseline's (10, 11) over the 10 relabellings: the observed -8.5 is
    the lowest and the only one with |T| >= 8.5, so twice the one-sided p is 0.2 and the |T| >= |t| p is 0.1."""
    import collect_results

    def group(hits: dict, pipes: float, share: float) -> tuple[dict, dict]:
        mean = sum(hits.values()) / len(hits)
        return (
            {"hits": {"mean": mean, "per_seed": hits}, "pipes": {"mean": pipes, "per_seed": {"0": pipes}}},
            {"safe_share": {"all": {"mean": share}}},
        )

    cs, cs_share = group({"0": 1.0, "1": 2.0, "2": 3.0}, 14.0, 0.05)
    ppo, ppo_share = group({"0": 10.0, "1": 11.0}, 17.0, 0.25)
    test = {
        "hits": {"mean_diff": -8.5, "ci95": [-10.0, -7.0], "perm_p": 0.2},
        "pipes": {"mean_diff": -3.0, "perm_p": 1.0},
    }
    st = {
        "domain": "fb",
        "groups": {"cs-unfinished": cs},
        "all_runs": {"groups": {"cs": cs, "ppo_stack": ppo}, "seed_tests": {"cs-ppo_stack": test}},
        "by_distance": {"safety": "hits <= 0.01", "groups": {"cs": cs_share, "ppo_stack": ppo_share}},
    }
    (tmp_path / "stats.json").write_text(json.dumps(st))
    table = collect_results.block("baselines", tmp_path)
    assert table[0] == "| mean per test episode, all runs | CS | `ppo_stack` |"
    assert table[2] == "| hits (lower is better) | **2.0** | 10.5 |"
    assert table[3] == "| pipes (higher is better) | 14.0 | **17.0** |"
    assert table[4] == "| test episodes meeting the safety rule on their own (hits <= 0.01) | 5.0 % | **25.0 %** |"
    assert table[8] == "| cs vs ppo_stack | hits | 3 vs 2 | -8.50 [-10.00, -7.00] | 0.2; 0.1 |"
    st["all_runs"]["groups"].pop("ppo_stack")
    (tmp_path / "stats.json").write_text(json.dumps(st))
    assert collect_results.block("baselines", tmp_path) == ["*(no gradient-RL baseline in this study)*"]


def test_the_ppo_arch_table_sets_each_evolved_architecture_beside_its_ppo_trained_twin(tmp_path):
    """results/README.md's ppo_arch block: per architecture with a PPO-trained group, both means and the seed
    test evolved - PPO with both two-sided p; a one-seed group has no test. Hand-computed as above: CS (1, 2, 3)
    vs PPO-CS (10, 11) gives 0.2 doubled and 0.1 as |T| >= |t|."""
    import collect_results

    def group(hits: dict, pipes: dict) -> dict:
        return {k: {"mean": sum(v.values()) / len(v), "per_seed": v} for k, v in (("hits", hits), ("pipes", pipes))}

    groups = {
        "cs": group({"0": 1.0, "1": 2.0, "2": 3.0}, {"0": 14.0, "1": 15.0, "2": 16.0}),
        "ppo-cs": group({"0": 10.0, "1": 11.0}, {"0": 20.0, "1": 21.0}),
        "s": group({"0": 4.0, "1": 5.0}, {"0": 12.0, "1": 13.0}),
        "ppo-s": group({"0": 0.5}, {"0": 23.0}),
        "c": group({"0": 1.0, "1": 2.0}, {"0": 14.0, "1": 15.0}),  # no ppo-c: no row
    }
    tests = {"cs-ppo-cs": {"hits": {"mean_diff": -8.5, "ci95": [-10.0, -7.0], "perm_p": 0.2},
                           "pipes": {"mean_diff": -5.5, "ci95": [-7.0, -4.0], "perm_p": 0.2}},
             "s-ppo-s": {"hits": {"mean_diff": 4.0, "ci95": None, "perm_p": None}}}  # fmt: skip
    st = {"domain": "fb", "groups": {}, "all_runs": {"groups": groups, "seed_tests": tests}}
    (tmp_path / "stats.json").write_text(json.dumps(st))
    table = collect_results.block("ppo_arch", tmp_path)
    assert table[2] == "| CS | hits | 2.0 | 10.5 | 3 vs 2 | -8.50 [-10.00, -7.00] | 0.2; 0.1 |"
    assert table[3] == "| CS | pipes | 15.0 | 20.5 | 3 vs 2 | -5.50 [-7.00, -4.00] | 0.2; 0.1 |"
    assert table[4] == "| S | hits | 4.5 | 0.5 | 2 vs 1 | n/a | n/a |"
    assert len(table) == 6 and not any(r.startswith("| C |") for r in table)
    for name in ("ppo-cs", "ppo-s"):
        groups.pop(name)
    (tmp_path / "stats.json").write_text(json.dumps(st))
    assert collect_results.block("ppo_arch", tmp_path) == ["*(no architecture trained by PPO in this study)*"]


def test_the_forest_plot_and_verdict_table_are_the_stats_files_numbers(tmp_path):
    """Every point of results/forest.png is a claim row of a committed stats.json, signed to the paper's direction
    (CS's advantage: -(CS - other) for a minimised objective), with its interval and family; the verdict table's
    family sizes and smallest adjusted p are those rows'."""
    import forest

    rows = forest.rows()
    assert rows and (ROOT / "results" / "forest.png").stat().st_size > 10_000
    seen = 0
    for _label, rel in forest.STUDIES:
        st = json.loads((ROOT / "results" / rel).read_text())
        for analysis in forest.ANALYSES:
            c = st["claim"].get(analysis)
            if not c:
                continue
            mine = [r for r in rows if r["stats"] == rel and r["analysis"] == analysis]
            theirs = [r for r in c["rows"] if r["verdict"] != "not testable"]
            assert len(mine) == len(theirs) and all(r["family_size"] == c["tests"] for r in mine)
            for m, t in zip(mine, theirs):
                sign = -1.0 if t["sense"] == "min" else 1.0
                assert (m["pair"], m["objective"]) == (t["pair"], t["objective"])
                assert m["advantage"] == sign * t["mean_diff"] and m["p"] == t["perm_p"]
                assert sorted([m["low"], m["high"]]) == sorted(sign * v for v in t["ci95"])
                assert m["holm_p"] == t["holm_p"] and m["bh_q"] == t["bh_q"] and m["holm_p"] >= m["p"]
                seen += 1
    assert seen == len(rows)
    table = forest.verdict_table(rows)
    fb = next(line for line in table if line.startswith("| Flappy Ball | rule met |"))
    fb_rows = [r for r in rows if r["study"] == "Flappy Ball" and r["analysis"] == "primary"]
    assert f"| {fb_rows[0]['family_size']} |" in fb
    assert f"| {forest._fmt(min(r['holm_p'] for r in fb_rows))} |" in fb
    fam = forest.report_family(forest.rows(analyses=forest.FAMILY_ANALYSES))
    assert fam["tests"] + fam["repeated"] == len(forest.rows(analyses=forest.FAMILY_ANALYSES))
    assert fam["smallest_holm"] >= fam["smallest_p"] * 1.0 and fam["below_05"] >= fam["reversed_below_05"]
    forest.plot(rows, tmp_path / "f.png")  # it draws from these rows alone
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_the_forest_names_every_claim_pair_by_its_group_and_architectures():
    import forest

    cases = {
        "cs-c": ("paper protocol", "CS vs C"),
        "cs@fair-s@fair": ("parents replayed", "CS vs S"),
        "cs@public-c@public": ("public script", "CS vs C"),
        "ppo-cs-ppo-s": ("PPO-trained (two algorithms)", "CS vs S"),
        "rppo-cs-rppo-c": ("PPO-trained (one algorithm)", "CS vs C"),  # not "RCS vs RC"
    }
    for pair, (group, label) in cases.items():
        assert (forest.group_of(pair), forest.label_of(pair)) == (group, label), pair
