"""tools/campaign/status.py reads the campaign's plan, results/ and a campaign directory as they are laid out."""

import json
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools" / "campaign"))
import status  # noqa: E402


@pytest.fixture
def fb_only(tmp_path, monkeypatch):
    """status.py's results/ patched to hold the committed evolved FB sweep alone (not the FB baselines, which
    joined results/fb once all six were in): tests that count runs do not age."""
    results = tmp_path / "results"
    (results / "fb").mkdir(parents=True)
    for arch in ("cs", "c", "s", "s_large"):
        for run in (ROOT / "results" / "fb").glob(f"{arch}_seed*"):
            (results / "fb" / run.name).symlink_to(run)
    monkeypatch.setattr(status, "RESULTS", results)
    return results


def test_the_plan_is_the_protocol_and_the_committed_runs_count_as_done(tmp_path, capsys, request):
    lines = status.plan()
    assert len(lines) == len(set(lines)) == 24 + 15 + 12  # FB 4 archs x 6 seeds, LL 3 x 5, baselines 2 x 2 x 3
    assert {ln for ln in lines if ln.startswith("fb ")} == {f"fb {a} {s}" for a in ("cs", "c", "s", "s_large")
                                                             for s in range(6)}
    assert {ln for ln in lines if ln.startswith("ll ")} == {f"ll {a} {s}" for a in ("cs", "c", "s") for s in range(5)}
    kinds = [ln.split()[0] for ln in lines]
    assert kinds == sorted(kinds, key=["fb", "ll", "baseline"].index)  # FB first, then LL, then the baselines
    committed = {p.parent.name for p in (ROOT / "results" / "fb").glob("*_seed*/summary.json")}
    for line in lines:
        done = status.state(line, tmp_path, set())[0] == "done"
        if line.startswith("fb "):
            assert done and f"{line.split()[1]}_seed{line.split()[2]}" in committed
    status.main(["--campaign", str(tmp_path), "--remaining"])
    remaining = capsys.readouterr().out.split("\n")[:-1]
    assert not any(ln.startswith("fb ") for ln in remaining)  # the FB sweep is committed
    assert remaining == [ln for ln in lines if not (status.where(ln, tmp_path)[1] / "summary.json").exists()]
    # with only the FB sweep committed (results/ patched), the rest of the plan is listed, in the plan's order
    request.getfixturevalue("fb_only")
    status.main(["--campaign", str(tmp_path), "--remaining"])
    remaining = capsys.readouterr().out.split("\n")[:-1]
    assert remaining == [ln for ln in lines if not ln.startswith("fb ")]
    assert "ll s 4" in remaining and remaining[-1] == "baseline ll ppo_stack 2"


def test_a_run_in_progress_reports_its_generation_and_a_finished_one_asks_to_be_collected(tmp_path, capsys,
                                                                                          fb_only):
    tmp_path = tmp_path / "campaign"
    run = tmp_path / "ll" / "ll_cs_seed4"
    (run / "tables").mkdir(parents=True)
    for g in range(7):
        (run / "tables" / f"gen_{g:05d}.npz").write_bytes(b"")
    (tmp_path / "queue.txt").write_text("ll cs 4\nll c 4\n")
    base = tmp_path / "baseline_ll" / "ll_ppo_stack_seed2" / "checkpoint"
    base.mkdir(parents=True)
    (base / "state.json").write_text(json.dumps({"timesteps": 123456}))
    done = tmp_path / "ll" / "ll_s_seed4" / "final"
    done.mkdir(parents=True)
    (done / "summary.json").write_text("{}")
    assert status.state("ll cs 4", tmp_path, {"ll cs 4"}) == (
        "started", f"generation 7 ({run}), queued to resume")
    assert status.state("ll c 4", tmp_path, {"ll c 4"}) == ("queued", "")
    assert status.state("ll s 4", tmp_path, set())[0] == "finished"
    assert status.state("baseline ll ppo_stack 2", tmp_path, set())[1].startswith("123,456 env steps")
    assert status.state("baseline ll ppo_stack 1", tmp_path, set()) == ("not queued", "")
    (tmp_path / "queue.txt").write_text("ll c 4\n")
    (tmp_path / "running_1.txt").write_text("ll cs 4\n")  # the line worker 1 was on when it was stopped
    status.main(["--campaign", str(tmp_path)])
    out = capsys.readouterr().out
    assert "fb: 24 done" in out and "ll: " in out and "1 finished" in out
    assert f"generation 7 ({run}), queued to resume" in out


def test_a_baseline_is_done_in_its_staging_folder_and_then_in_its_domain(tmp_path, capsys, fb_only):
    campaign = tmp_path / "campaign"
    finished = campaign / "baseline_fb" / "fb_ppo_stack_seed1" / "final"
    finished.mkdir(parents=True)
    (finished / "summary.json").write_text("{}")
    # a finished baseline is to be collected into the staging folder, not into results/fb (whose study it would change)
    assert status.state("baseline fb ppo_stack 1", campaign, set()) == (
        "finished", f"not yet in results/: python tools/collect_results.py {finished.parent.parent} "
                    f"{fb_only / 'baselines' / 'fb'}")
    staged = fb_only / "baselines" / "fb" / "ppo_stack_seed0"
    staged.mkdir(parents=True)
    (staged / "summary.json").write_text(json.dumps({"rule_met": False, "wall_time_s": 1500.0}))
    assert status.state("baseline fb ppo_stack 0", campaign, set()) == ("done", "rule not met, 25 min")
    assert status.time_left("baseline fb ppo_stack 1", campaign) == 1500.0  # the staged runs of its kind
    status.main(["--campaign", str(campaign), "--remaining"])
    remaining = capsys.readouterr().out.split("\n")[:-1]
    assert "baseline fb ppo_stack 0" not in remaining and "baseline fb ppo_stack 1" in remaining
    # moved into its domain (with the rest of the domain's baselines), it is read there
    joined = tmp_path / "fb_joined"
    (joined / "ppo_stack_seed0").mkdir(parents=True)
    (joined / "ppo_stack_seed0" / "summary.json").write_text(json.dumps({"rule_met": True, "rule_met_at": 98304,
                                                                         "wall_time_s": 600.0}))
    shutil.rmtree(fb_only / "fb")
    (fb_only / "fb").symlink_to(joined)
    assert status.where("baseline fb ppo_stack 0", campaign)[1] == fb_only / "fb" / "ppo_stack_seed0"
    assert status.state("baseline fb ppo_stack 0", campaign, set()) == ("done", "rule met at 98304, 10 min")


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
        "running", f"generation 10 ({run}), 4.0 s/generation, ~6 min to generation 100")
    assert status.time_left("ll c 9", tmp_path) == pytest.approx(360.0)
    (run / "config.yaml").write_text("arch: c\nworkers: 2\nevolution:\n  population: 96\n  generations: 100\n")
    assert status.time_left("ll c 9", tmp_path) == pytest.approx(720.0)  # core time: 360 s on two processes
    # a run not started: the median core time of the committed runs of its kind (CS seeds 0-2 ran on one
    # process, 3 and 4 with workers=2: LL CS seed 3's 7,689 s count twice); a baseline without any: unknown
    cores = sorted(json.loads((d / "summary.json").read_text())["wall_time_s"] * status.processes(d)
                   for d in (ROOT / "results" / "ll").glob("cs_seed*") if (d / "summary.json").exists())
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

    c1 = json.loads((ROOT / "results" / "fb" / "c_seed1" / "summary.json").read_text())
    cs5 = json.loads((ROOT / "results" / "fb" / "cs_seed5" / "summary.json").read_text())
    # the values typed into results/README.md's FB table before this tool existed
    assert collect_results.row(c1) == "| C seed 1 | met at generation 1178 | 0.00, 25.00 | 3.30, 23.48 | 26 min |"
    assert collect_results.row(cs5).startswith(
        "| CS seed 5 | **not met** in 2500 generations | 14.65, 22.35 (no safe individual) | 32.82, 19.14 |")
    fb = [json.loads(p.read_text()) for p in sorted((ROOT / "results" / "fb").glob("*_seed*/summary.json"))]
    table = collect_results.costs(fb)
    assert [ln.split(" | ")[0] for ln in table[2:]] == ["| cs", "| c", "| s", "| s_large", "| ppo_stack",
                                                        "| recurrent_ppo"]
    # a baseline's cost is its training and its rule checks: FB ppo_stack seeds 0-2 trained 1,146,880, 516,096
    # and 458,752 steps in 689, 330 and 253 s and played 250,000, 140,000 and 130,000 steps in checks and
    # validation (50,000 of each are the validation's: its summary's validation.env_steps), the checks taking
    # 27, 11 and 9 s
    assert table[6].startswith("| ppo_stack | 3 | 3 | 11,845 | 0.8 M; 0.5-1.3 M | 7 min; 4-12 min |")
    assert table[2].startswith("| cs | 6 | 0 | 1,207 | 2,400.0 M; 2,400.0-2,400.0 M |")  # 2500 generations each
    assert table[4].startswith("| s | 6 | 4 | 287 |")  # S met the rule in 4 of 6 runs
    baseline = {**c1, "arch": "ppo_stack", "rule_met_at": 120000, "rule_met_at_unit": "env steps",
                "timesteps": 3000000}
    del baseline["generations"]
    assert collect_results.row(baseline).startswith("| `ppo_stack` seed 1 | met at env step 120,000 |")
    missed = {**baseline, "rule_met": False, "rule_met_at": None}  # a baseline that used its whole budget
    assert collect_results.row(missed).startswith("| `ppo_stack` seed 1 | **not met** in 3,000,000 env steps |")
    # core time = wall time x evaluation processes: LL CS seed 3 ran 7,689 s with workers=2 (its config.yaml)
    ll = {f"{s['arch']}_seed{s['seed']}": s for s in collect_results.load(ROOT / "results" / "ll")}
    assert ll["cs_seed3"]["workers"] == 2 and ll["cs_seed0"]["workers"] == 1
    assert collect_results.costs([ll["cs_seed3"]])[2].endswith("| 128 min; 128-128 min | 256 min; 256-256 min |")
    assert collect_results.costs([ll["cs_seed0"], ll["cs_seed3"]])[2].endswith(
        f"| {(ll['cs_seed0']['wall_time_s'] + 7689.2) / 120:.0f} min; 128-219 min | "
        f"{(ll['cs_seed0']['wall_time_s'] + 2 * 7689.2) / 120:.0f} min; 219-256 min |")
    # the facts of LL CS seed 3 as results/README.md's paragraph gives them (typed before --facts existed)
    text = collect_results.facts(ROOT / "results" / "ll" / "cs_seed3")
    assert "65.5 (691), 129.1 (781), 138.9 (1445), 177.3 (1453)" in text
    assert "best offspring -61.6, median offspring -154.1" in text and "mean -178.97, median -160.37" in text
    assert text.endswith("308 M env steps, 128 min")
    unknown = collect_results.costs([{**ll["cs_seed0"], "workers": 0}])[2]
    assert unknown.endswith("n/a (a run with workers=0: one per core) |")


def test_a_worker_resumes_its_own_line_first_and_sets_a_failed_run_aside(tmp_path):
    """worker.sh with a stand-in interpreter that exits with the seed's value (0 done, 130 interrupted, 1 failed)."""
    import subprocess

    for d in ("logs", "code", "code_v2", "code_baseline"):
        (tmp_path / d).mkdir()
    (tmp_path / "code_v1_runs.txt").write_text("fb cs 0\n")
    (tmp_path / "queue.lock").touch()
    fake = tmp_path / "fakepy"
    fake.write_text('#!/bin/bash\nfor a in "$@"; do case $a in seed=*) s=${a#seed=};; esac; done\n'
                    'echo "$(pwd) $*" >> "$CAMPAIGN/calls.txt"; exit $s\n')
    fake.chmod(0o755)
    worker = ROOT / "tools" / "campaign" / "worker.sh"
    env = {"CAMPAIGN": str(tmp_path), "PY": str(fake), "PATH": "/usr/bin:/bin"}
    (tmp_path / "running_1.txt").write_text("ll s 0\n")  # what worker 1 was on when the last session ended
    (tmp_path / "queue.txt").write_text("fb cs 0\nll c 1\nbaseline ll ppo_stack 130\nll cs 0\n")
    subprocess.run(["bash", str(worker), "1"], env=env, check=True, timeout=60)
    calls = (tmp_path / "calls.txt").read_text().splitlines()
    assert [c.split()[0] for c in calls] == [str(tmp_path / d) for d in ("code_v2", "code", "code_v2", "code_baseline")]
    assert "train.py -m +domain=ll arch=s seed=0" in calls[0] and f"hydra.sweep.dir={tmp_path}/ll" in calls[0]
    assert "baseline.py -m +domain=ll algo=ppo_stack seed=130" in calls[3]
    assert (tmp_path / "failed.txt").read_text() == "ll c 1\n"  # exit 1: set aside, the worker went on
    assert (tmp_path / "running_1.txt").read_text() == "baseline ll ppo_stack 130\n"  # interrupted: kept, stopped
    assert (tmp_path / "queue.txt").read_text() == "ll cs 0\n"
    log = (tmp_path / "logs" / "queue.log").read_text()
    assert "worker 1 end ll s 0 rc=0" in log and "failed: ll c 1" in log and "stopped: baseline ll ppo_stack 130" in log
    assert "workers=1 " in calls[0]  # one evaluation process per run unless WORKERS says otherwise
    (tmp_path / "running_1.txt").unlink()
    subprocess.run(["bash", str(worker), "1"], env=dict(env, WORKERS="2"), check=True, timeout=60)
    last = (tmp_path / "calls.txt").read_text().splitlines()[-1]
    assert "arch=cs seed=0 workers=2 " in last and (tmp_path / "queue.txt").read_text() == ""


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
