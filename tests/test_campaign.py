"""tools/campaign/status.py reads the campaign's plan, results/ and a campaign directory as they are laid out."""

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import run_summary

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools" / "campaign"))
import status  # noqa: E402


@pytest.fixture
def no_results(tmp_path, monkeypatch):
    """status.py's results/ patched to an empty folder: tests that count runs do not age with the campaign."""
    results = tmp_path / "results"
    results.mkdir()
    monkeypatch.setattr(status, "RESULTS", results)
    return results


def test_the_plan_is_the_protocol_in_its_order(tmp_path, capsys, no_results):
    lines = status.plan()
    assert len(lines) == len(set(lines)) == 15 + 24 + 15 + 6 + 18
    folders = [ln.split()[0] if not ln.startswith("baseline") else "baseline" for ln in lines]
    public = [ln for ln in lines if ln.startswith("fb_public ")]  # the ablation as the authors' script ran
    assert public == [
        f"fb_public {a} {s} stop_early=false evolution.generations=250" for s in range(6) for a in ("cs", "c", "s")
    ]
    assert lines.index(public[0]) < lines.index("fb cs 2")
    fair = status.plan(status.plan_file("fb_fair"))  # the ablation that replays the parents: a campaign of its own
    assert fair == [f"fb_fair {a} {s} protocol=fair" for s in range(6) for a in ("cs", "c", "s")]
    commit = (status.HERE / "code_commit_fb_fair.txt").read_text().split()
    assert re.fullmatch(r"[0-9a-f]{40}", [w for w in commit if not w.startswith("#")][-1])
    lines_main = [ln for ln in lines if not ln.startswith("fb_public")]
    folders = [ln.split()[0] if not ln.startswith("baseline") else "baseline" for ln in lines_main]
    assert {ln for ln in lines if ln.startswith("fb ")} == {
        f"fb {a} {s}" for a in ("cs", "c", "s", "s_large") for s in range(6)
    }
    assert {ln for ln in lines if ln.startswith("drive ")} == {
        f"drive {a} {s}" for a in ("cs", "c", "s") for s in range(5)
    }
    long = [ln for ln in lines if ln.startswith("drive_long ")]
    assert len(long) == 15 and all(ln.endswith(" stop_early=false evolution.generations=500") for ln in long)
    assert folders[:15] == ["drive"] * 15 and folders[-6:] == ["baseline"] * 6  # the short runs first
    assert {ln for ln in lines if ln.startswith("baseline")} == {
        f"baseline fb {a} {s}" for a in ("ppo_stack", "recurrent_ppo") for s in range(3)
    }
    run, result = status.where(long[0], tmp_path)
    assert run == tmp_path / "drive_long" / "drive_cs_seed0" and result == no_results / "drive_long" / "cs_seed0"
    assert status.where("baseline fb ppo_stack 2", tmp_path) == (
        tmp_path / "baseline_fb" / "fb_ppo_stack_seed2",
        no_results / "fb" / "ppo_stack_seed2",
    )
    status.main(["--campaign", str(tmp_path), "--remaining"])
    assert capsys.readouterr().out.split("\n")[:-1] == lines  # nothing committed: the whole plan, in order
    done = no_results / "fb" / "cs_seed0"
    done.mkdir(parents=True)
    (done / "summary.json").write_text(json.dumps({"rule_met": False, "wall_time_s": 60.0}))
    status.main(["--campaign", str(tmp_path), "--remaining"])
    assert capsys.readouterr().out.split("\n")[:-1] == [ln for ln in lines if ln != "fb cs 0"]
    with pytest.raises(SystemExit):  # no campaign directory named: a clear usage error, not a machine's path
        status.main([])


def test_a_run_in_progress_reports_its_generation_and_a_finished_one_asks_to_be_collected(tmp_path, capsys, no_results):
    tmp_path = tmp_path / "campaign"
    run = tmp_path / "fb" / "fb_cs_seed4"
    (run / "tables").mkdir(parents=True)
    for g in range(7):
        (run / "tables" / f"gen_{g:05d}.npz").write_bytes(b"")
    (tmp_path / "queue.txt").write_text("fb cs 4\nfb c 4\n")
    base = tmp_path / "baseline_fb" / "fb_ppo_stack_seed2" / "checkpoint"
    base.mkdir(parents=True)
    (base / "state.json").write_text(json.dumps({"timesteps": 123456}))
    done = tmp_path / "fb" / "fb_s_seed4" / "final"
    done.mkdir(parents=True)
    (done / "summary.json").write_text("{}")
    assert status.state("fb cs 4", tmp_path, {"fb cs 4"}) == ("started", f"generation 7 ({run}), queued to resume")
    assert status.state("fb c 4", tmp_path, {"fb c 4"}) == ("queued", "")
    assert status.state("fb s 4", tmp_path, set()) == (
        "finished",
        f"not yet in results/: python tools/collect_results.py {tmp_path / 'fb'} {no_results / 'fb'}",
    )
    assert status.state("baseline fb ppo_stack 2", tmp_path, set())[1].startswith("123,456 env steps")
    assert status.state("baseline fb ppo_stack 1", tmp_path, set()) == ("not queued", "")
    (tmp_path / "queue.txt").write_text("fb c 4\n")
    (tmp_path / "running_1.txt").write_text("fb cs 4\n")  # the line worker 1 was on when it was stopped
    status.main(["--campaign", str(tmp_path)])
    out = capsys.readouterr().out
    assert "drive: 15 not queued" in out and "fb: " in out and "1 finished" in out
    assert f"generation 7 ({run}), queued to resume" in out


def test_a_running_evolved_run_reports_its_pace_and_time_left_and_a_stopped_one_does_not(tmp_path):
    import os
    import time

    run = tmp_path / "ll" / "ll_c_seed9"  # a seed the plan never commits: the test does not age with the campaign
    (run / "tables").mkdir(parents=True)
    (run / "config.yaml").write_text("arch: c\nevolution:\n  population: 96\n  generations: 100\n")
    now = time.time()
    # 10 generations 4 s apart, with a 2-hour pause (a session's end) after the fourth: the median gap is 4 s
    stamps = [now - 7200 - 4 * (3 - g) if g < 4 else now - 4 * (9 - g) for g in range(10)]
    for g, t in enumerate(stamps):
        f = run / "tables" / f"gen_{g:05d}.npz"
        f.write_bytes(b"")
        os.utime(f, (t, t))
    # (100 - 10) generations x 4 s = 360 s
    assert status.state("ll c 9", tmp_path, {"ll c 9"}) == (  # a running run is not "queued to resume"
        "running",
        f"generation 10 ({run}), 4.0 s/generation, ~6 min to generation 100",
    )
    assert status.time_left("ll c 9", tmp_path) == pytest.approx(360.0)
    (run / "config.yaml").write_text("arch: c\nworkers: 2\nevolution:\n  population: 96\n  generations: 100\n")
    assert status.time_left("ll c 9", tmp_path) == pytest.approx(720.0)  # core time: 360 s on two processes
    # a run not started: the median core time of the committed runs of its kind (CS seeds 0-2 ran on one
    # process, 3 and 4 with workers=2: LL CS seed 3's 7,689 s count twice); a baseline without any: unknown
    cores = sorted(
        json.loads((d / "summary.json").read_text())["wall_time_s"] * status.processes(d)
        for d in (ROOT / "results" / "ll").glob("cs_seed*")
        if (d / "summary.json").exists()
    )
    assert status.processes(ROOT / "results" / "ll" / "cs_seed3") == 2
    assert status.processes(ROOT / "results" / "ll" / "cs_seed0") == 1
    assert cores and status.time_left("ll cs 9", tmp_path) == cores[len(cores) // 2]
    assert status.time_left("baseline ll never_run 2", tmp_path) is None
    for g, t in enumerate(stamps):  # the same run, its last table written an hour ago: not running, no estimate
        os.utime(run / "tables" / f"gen_{g:05d}.npz", (t - 3600, t - 3600))
    assert status.state("ll c 9", tmp_path, {"ll c 9"}) == ("started", f"generation 10 ({run}), queued to resume")


def test_results_rows_and_costs_read_the_committed_summaries():
    sys.path.insert(0, str(ROOT / "tools"))
    import collect_results

    from cskill.summary import RunSummary

    c1 = RunSummary.read(ROOT / "results" / "fb_superseded" / "c_seed1" / "summary.json")
    cs5 = RunSummary.read(ROOT / "results" / "fb_superseded" / "cs_seed5" / "summary.json")
    # the values typed into results/README.md's FB table before this tool existed
    assert collect_results.row(c1) == "| C seed 1 | met at generation 1178 | 0.00, 25.00 | 3.30, 23.48 | 26 min |"
    assert collect_results.row(cs5).startswith(
        "| CS seed 5 | **not met** in 2500 generations | 14.65, 22.35 (no safe individual) | 32.82, 19.14 |"
    )
    fb = collect_results.load(ROOT / "results" / "fb_superseded")
    table = collect_results.costs(fb)
    assert [ln.split(" | ")[0] for ln in table[2:]] == [
        "| cs",
        "| c",
        "| s",
        "| s_large",
        "| ppo_stack",
        "| recurrent_ppo",
    ]
    # a baseline's cost is its training and its rule checks: FB ppo_stack seeds 0-2 trained 1,146,880, 516,096
    # and 458,752 steps in 689, 330 and 253 s and played 250,000, 140,000 and 130,000 steps in checks and
    # validation (50,000 of each are the validation's: its summary's validation.env_steps), the checks taking
    # 27, 11 and 9 s
    assert table[6].startswith("| ppo_stack | 3 | 3 | 11,845 | 0.8 M; 0.5-1.3 M | 7 min; 4-12 min |")
    assert table[2].startswith("| cs | 6 | 0 | 1,207 | 2,400.0 M; 2,400.0-2,400.0 M |")  # 2500 generations each
    assert table[4].startswith("| s | 6 | 4 | 287 |")  # S met the rule in 4 of 6 runs
    baseline = dataclasses.replace(
        c1, kind="baseline", arch="ppo_stack", rule_met_at=120000, timesteps=3000000, generations=None
    )
    assert collect_results.row(baseline).startswith("| `ppo_stack` seed 1 | met at env step 120,000 |")
    missed = dataclasses.replace(baseline, rule_met=False, rule_met_at=None)  # it used its whole budget
    assert collect_results.row(missed).startswith("| `ppo_stack` seed 1 | **not met** in 3,000,000 env steps |")
    # core time = wall time x evaluation processes: LL CS seed 3 ran 7,689 s with workers=2 (its config.yaml)
    ll = {f"{r.summary.arch}_seed{r.summary.seed}": r for r in collect_results.load(ROOT / "results" / "ll")}
    assert ll["cs_seed3"].workers == 2 and ll["cs_seed0"].workers == 1
    assert collect_results.costs([ll["cs_seed3"]])[2].endswith("| 128 min; 128-128 min | 256 min; 256-256 min |")
    assert collect_results.costs([ll["cs_seed0"], ll["cs_seed3"]])[2].endswith(
        f"| {(ll['cs_seed0'].summary.wall_time_s + 7689.2) / 120:.0f} min; 128-219 min | "
        f"{(ll['cs_seed0'].summary.wall_time_s + 2 * 7689.2) / 120:.0f} min; 219-256 min |"
    )
    # the facts of LL CS seed 3 as results/README.md's paragraph gives them (typed before --facts existed)
    text = collect_results.facts(ROOT / "results" / "ll" / "cs_seed3")
    assert "65.5 (691), 129.1 (781), 138.9 (1445), 177.3 (1453)" in text
    assert "best offspring -61.6, median offspring -154.1" in text and "mean -178.97, median -160.37" in text
    assert text.endswith("308 M env steps, 128 min")
    unknown = collect_results.costs([dataclasses.replace(ll["cs_seed0"], workers=0)])[2]
    assert unknown.endswith("n/a (a run with workers=0: one per core) |")


def test_a_worker_resumes_its_own_line_first_and_sets_a_failed_run_aside(tmp_path):
    """worker.sh with a stand-in interpreter that exits with the seed's value (0 done, 130 interrupted, 1 failed)."""
    import subprocess

    for d in ("logs", "code"):
        (tmp_path / d).mkdir()
    (tmp_path / "queue.lock").touch()
    fake = tmp_path / "fakepy"
    fake.write_text(
        '#!/bin/bash\nfor a in "$@"; do case $a in seed=*) s=${a#seed=};; esac; done\n'
        'echo "$(pwd) $*" >> "$CAMPAIGN/calls.txt"; exit $s\n'
    )
    fake.chmod(0o755)
    worker = ROOT / "tools" / "campaign" / "worker.sh"
    env = {"CAMPAIGN": str(tmp_path), "PY": str(fake), "PATH": "/usr/bin:/bin"}
    (tmp_path / "running_1.txt").write_text("fb s 0\n")  # what worker 1 was on when the last session ended
    (tmp_path / "queue.txt").write_text(
        "drive_long cs 0 stop_early=false evolution.generations=500\nfb c 1\nbaseline fb ppo_stack 130\nfb cs 0\n"
    )
    subprocess.run(["bash", str(worker), "1"], env=env, check=True, timeout=60)
    calls = (tmp_path / "calls.txt").read_text().splitlines()
    assert [c.split()[0] for c in calls] == [str(tmp_path / "code")] * 4  # one frozen clone for every run
    assert "train.py -m +domain=fb arch=s seed=0 workers=1 " in calls[0]
    assert f"hydra.sweep.dir={tmp_path}/fb" in calls[0]
    assert (
        "train.py -m +domain=drive arch=cs seed=0 workers=1 stop_early=false evolution.generations=500 "
        f"hydra.sweep.dir={tmp_path}/drive_long"
    ) in calls[1]  # a folder's variant: its domain, its overrides
    assert f"baseline.py -m +domain=fb algo=ppo_stack seed=130 hydra.sweep.dir={tmp_path}/baseline_fb" in calls[3]
    assert (tmp_path / "failed.txt").read_text() == "fb c 1\n"  # exit 1: set aside, the worker went on
    assert (tmp_path / "running_1.txt").read_text() == "baseline fb ppo_stack 130\n"  # interrupted: kept, stopped
    assert (tmp_path / "queue.txt").read_text() == "fb cs 0\n"
    log = (tmp_path / "logs" / "queue.log").read_text()
    assert "worker 1 end fb s 0 rc=0" in log and "failed: fb c 1" in log and "stopped: baseline fb ppo_stack 130" in log
    (tmp_path / "running_1.txt").unlink()
    subprocess.run(["bash", str(worker), "1"], env=dict(env, WORKERS="2"), check=True, timeout=60)
    last = (tmp_path / "calls.txt").read_text().splitlines()[-1]
    assert "arch=cs seed=0 workers=2 " in last and (tmp_path / "queue.txt").read_text() == ""
    missing = subprocess.run(
        ["bash", str(worker), "1"], env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=60
    )
    assert missing.returncode != 0 and "set CAMPAIGN" in missing.stderr


def test_beside_runs_a_command_in_its_own_session_at_low_autogroup_priority():
    import subprocess

    beside = str(ROOT / "tools" / "campaign" / "beside.sh")
    usage = subprocess.run([beside], capture_output=True, text=True)
    assert usage.returncode == 2 and "usage:" in usage.stderr
    assert subprocess.run([beside, "false"]).returncode == 1  # the command's exit status comes back
    assert subprocess.run([beside, "true"]).returncode == 0
    autogroup = Path("/proc/self/autogroup")
    fields = autogroup.read_text().split() if autogroup.exists() else []
    if len(fields) != 3 or not fields[0].startswith("/autogroup-"):
        # CI's sandbox has the file but leaves it empty: no autogroups to check there
        pytest.skip(f"this kernel reports no autogroup ({autogroup}: {fields!r})")
    mine = fields[0]
    out = subprocess.run([beside, "cat", "/proc/self/autogroup"], capture_output=True, text=True, check=True).stdout
    group, _, nice = out.split()
    assert nice == "15" and group != mine  # a new session's group, lowered; this test's own is untouched
    assert Path("/proc/self/autogroup").read_text().split()[0] == mine


def test_the_ppo_arch_campaign_has_its_own_plan_and_code_and_names_runs_by_architecture(tmp_path, capsys, no_results):
    """evolution's architectures trained by PPO: FB and LL, cs/c/s, seeds 0-4, from their own frozen commit;
    a line's run is ppo-ARCH_seedN, in its sweep as Hydra names it (``fb_ppo-cs_seed0``)."""
    lines = status.plan(status.plan_file("ppo_arch"))
    assert lines == [
        f"baseline {d} ppo_arch {s} arch={a}" for d in ("fb", "ll") for s in range(5) for a in ("cs", "c", "s")
    ]
    assert status.where("baseline fb ppo_arch 3 arch=c", tmp_path) == (
        tmp_path / "baseline_fb" / "fb_ppo-c_seed3",
        no_results / "fb" / "ppo-c_seed3",
    )
    commit = (status.HERE / "code_commit_ppo_arch.txt").read_text().split()
    assert re.fullmatch(r"[0-9a-f]{40}", [w for w in commit if not w.startswith("#")][-1])
    status.main(["--campaign", str(tmp_path), "--plan", "ppo_arch", "--remaining"])
    assert capsys.readouterr().out.split("\n")[:-1] == lines


def test_the_ll_campaign_is_the_paper_protocol_on_todays_operators_from_a_commit_that_records_them(no_results):
    """LL's evolved runs again: cs/c/s, seeds 0-4, interleaved by seed, from a commit whose summaries record the
    SBX and mutation settings (``Evolution.operators``, added in that commit: it must be an ancestor of HEAD)."""
    lines = status.plan(status.plan_file("ll"))
    assert lines == [f"ll {a} {s}" for s in range(5) for a in ("cs", "c", "s")]
    commit = [w for w in (status.HERE / "code_commit_ll.txt").read_text().split() if not w.startswith("#")][-1]
    assert re.fullmatch(r"[0-9a-f]{40}", commit)
    got = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-t", commit], capture_output=True, text=True)
    if got.returncode != 0:
        pytest.skip("a shallow clone without the campaign's commit")
    source = subprocess.run(
        ["git", "-C", str(ROOT), "show", f"{commit}:cskill/trainer.py"], capture_output=True, text=True, check=True
    ).stdout
    assert '"operators": evo.operators()' in source


def test_the_tuning_campaign_gives_every_architecture_the_same_grid_seed_and_budget(tmp_path, no_results):
    """rppo_arch's tuning: per domain, cs, c and s each on the same three learning rates, one seed outside 0-4,
    one budget; a line's run is rppo-ARCH_seed7 in its setting's folder."""
    lines = status.plan(status.plan_file("rppo_tune"))
    budget = {"ll": 3_000_000, "fb": 5_000_000}
    assert lines == [
        f"baseline {d}_tune_lr{lr} rppo_arch 7 arch={a} algo.learning_rate={lr} total_timesteps={budget[d]}"
        for d in ("ll", "fb")
        for lr in ("1e-4", "3e-4", "1e-3")
        for a in ("cs", "c", "s")
    ]
    assert status.where(lines[1], tmp_path) == (
        tmp_path / "baseline_ll_tune_lr1e-4" / "ll_rppo-c_seed7",
        no_results / "ll_tune_lr1e-4" / "rppo-c_seed7",
    )


def test_a_tuning_setting_is_chosen_on_validation_by_the_domains_own_rule(tmp_path):
    """LL: among the settings whose run meets the safety rule on validation (reward >= 200), the fastest lander;
    none does: the highest reward. The test grid is never read (no study in a tuning folder)."""
    import tuning

    def run(setting: str, arch: str, reward: float, landing: float) -> None:
        d = tmp_path / f"ll_tune_{setting}" / f"{arch}_seed7"
        d.mkdir(parents=True)
        scores = {"reward": {"mean": reward}, "landing_time": {"mean": landing}}
        summary = run_summary(arch, 7, rule_met_at=1, kind="baseline", algo="rppo_arch", timesteps=1)
        (d / "summary.json").write_text(json.dumps({**summary.to_dict(), "validation": {"scores": scores}}))

    run("lr1e-4", "rppo-cs", 210.0, 400.0)
    run("lr3e-4", "rppo-cs", 230.0, 450.0)  # safer, slower: not chosen
    run("lr1e-3", "rppo-cs", 150.0, 100.0)  # fastest but unsafe: not chosen
    run("lr1e-4", "rppo-s", 120.0, 300.0)
    run("lr3e-4", "rppo-s", 180.0, 500.0)  # none safe: the highest reward
    found = tuning.runs("ll", tmp_path)
    assert tuning.choose("ll", found) == {"rppo-cs": "lr1e-4", "rppo-s": "lr3e-4"}


def test_the_ll_optimizer_arm_runs_each_architecture_at_its_tuned_setting(tmp_path, no_results):
    """plan_rppo_ll: seeds 0-4 of cs, c and s, each at the learning rate its committed tuning runs chose on
    validation (tools/tuning.py), with the tuning's budget and code; into LL's study folder."""
    import tuning

    chosen = tuning.choose("ll", tuning.runs("ll", ROOT / "results"))
    assert set(chosen) == {"rppo-cs", "rppo-c", "rppo-s"}
    lines = status.plan(status.plan_file("rppo_ll"))
    want = [
        f"baseline ll_deap rppo_arch {s} arch={a} algo.learning_rate={chosen['rppo-' + a][2:]} total_timesteps=3000000"
        for s in range(5)
        for a in ("cs", "c", "s")
    ]
    assert lines == want
    tune = [ln for ln in status.plan(status.plan_file("rppo_tune")) if ln.startswith("baseline ll_")]
    assert {ln.split("total_timesteps=")[1] for ln in tune} == {"3000000"}  # the tuning's budget

    def commit(name: str) -> list[str]:
        text = (ROOT / "tools" / "campaign" / f"code_commit_{name}.txt").read_text()
        return [ln for ln in text.splitlines() if ln[:1] != "#"]

    assert commit("rppo_ll") == commit("rppo_tune")  # the tuning's code
    assert status.where(lines[0], tmp_path)[1] == no_results / "ll_deap" / "rppo-cs_seed0"
