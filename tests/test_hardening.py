"""A hostile or careless user's inputs: files that would run code, two writers, dead parents, huge sizes, bad
command lines. Each case is refused at once with a message that names the key or file and the fix."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cskill.config import load_domain, plain
from cskill.network_file import NetworkFileError, read_network, save_network
from cskill.networks import count_params
from cskill.run import RunLock
from tests.helpers import run_summary

ROOT = Path(__file__).resolve().parent.parent
PROBE = "cskill_probe_module"


def _probe(tmp_path: Path) -> Path:
    """A module that leaves a marker when it is imported (what foreign code named by a file would do)."""
    (tmp_path / f"{PROBE}.py").write_text(
        "from pathlib import Path\n"
        f"Path({str(tmp_path / 'imported')!r}).write_text('yes')\n"
        "def fn(*a, **k):\n    raise SystemExit('called')\n"
    )
    return tmp_path / "imported"


def _network(path: Path, domain) -> Path:
    import numpy as np

    d = load_domain("fb")
    n = count_params("s", 6, 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_network(path, np.zeros(n, np.float32), "s", 6, 2, domain, 0, 1, {"hits": 0.0, "pipes": 0.0})
    (path.parent / "summary.json").write_text(json.dumps(run_summary("s", 0, domain=d.name, rule_met_at=0).to_dict()))
    return path


def unwritable_dir(tmp_path: Path) -> Path:
    """A directory path this process cannot create or write: read-only for a user; under /sys for root (whom no
    permission bit stops)."""
    if os.geteuid() != 0:
        d = tmp_path / "read_only"
        d.mkdir()
        d.chmod(0o500)
        return d / "inside"
    d = Path("/sys/cskill_test_unwritable")
    try:
        d.mkdir()
    except PermissionError:
        return d
    d.rmdir()
    pytest.skip("no unwritable place for root on this machine")


def _study(tmp_path: Path, *args: str, out: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}:{ROOT}"}
    out = out or tmp_path / "study"
    return subprocess.run(
        [
            sys.executable,
            "generalize.py",
            *args,
            f"out={out}",
            "grid_steps=2",
            "episodes=1",
            "workers=1",
            "progress=false",
            "animate=false",
            "behaviour=false",
            f"reference_cache={tmp_path / 'cache'}",
            "episode_cache=null",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_a_network_file_cannot_choose_what_the_study_imports(tmp_path):
    marker = _probe(tmp_path)
    foreign_env = dataclasses.replace(load_domain("fb"), env_id=f"{PROBE}:Probe-v0")
    _network(tmp_path / "a" / "final" / "network.pt", foreign_env)
    out = _study(tmp_path, f"runs=[{tmp_path / 'a'}]", "references=false")
    assert out.returncode != 0 and "domain.env_id: file" in out.stderr and "installed" in out.stderr
    assert not marker.exists()  # refused before gymnasium could import the module the file names
    foreign_refs = dataclasses.replace(load_domain("fb"), references={"planner": f"{PROBE}:fn"})
    _network(tmp_path / "b" / "final" / "network.pt", foreign_refs)
    out = _study(tmp_path, f"runs=[{tmp_path / 'b'}]", "references=true")
    assert out.returncode == 0, out.stderr[-2000:]
    assert not marker.exists()  # the installed domain's references were played, not the file's
    stats = json.loads((tmp_path / "study" / "stats.json").read_text())
    assert set(stats["references"]["references"]) == set(load_domain("fb").references)


def test_an_embedded_config_is_plain_data_never_interpolated(tmp_path, monkeypatch):
    monkeypatch.setenv("CSKILL_SECRET", "s3cret")
    d = dataclasses.replace(load_domain("fb"), action_labels=["${oc.env:CSKILL_SECRET}", "forward"])
    path = _network(tmp_path / "final" / "network.pt", d)
    with pytest.raises(NetworkFileError, match=r"interpolations .* at action_labels\[0\]"):
        read_network(path)
    assert plain(load_domain("fb"))["action_labels"] == ["flap", "forward"]


def test_a_second_study_on_the_same_out_is_refused_at_once(tmp_path):
    import time

    net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = tmp_path / "study"
    args = [
        sys.executable,
        "generalize.py",
        f"runs=[{net.parent.parent}]",
        f"out={out}",
        "episodes=1",
        "workers=1",
        "progress=false",
        "animate=false",
        "behaviour=false",
        "references=false",
        "episode_cache=null",
    ]
    first = subprocess.Popen(
        [*args, "grid_steps=8"], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / ".lock").exists():  # the event: the first study holds the directory
            assert first.poll() is None and time.monotonic() < deadline, "the first study never took its lock"
            time.sleep(0.05)
        second = subprocess.run([*args, "grid_steps=2"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
        assert second.returncode != 0 and "in use by another running process" in second.stderr
        assert "out=" in second.stderr
        assert first.poll() is None  # refused while the first was still at work
    finally:
        _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err[-2000:]
    assert (out / "stats.json").exists() and (out / "report.md").exists()
    assert not (out / "INCOMPLETE").exists()
    with RunLock(out, choose="out="):  # the lock file stays, released: the next study takes it
        pass


@pytest.mark.parametrize("kind", ["file", "read-only"])
def test_a_study_into_an_unusable_out_says_so(tmp_path, kind):
    net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
    if kind == "file":
        out = tmp_path / "out"
        out.write_text("not a directory")
    else:
        out = unwritable_dir(tmp_path)
    res = _study(tmp_path, f"runs=[{net.parent.parent}]", "references=false", out=out)
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert ("is a file" if kind == "file" else "not writable") in res.stderr


def _children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (from /proc)."""
    kids = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            kids.add(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z"


@pytest.mark.parametrize("program", ["train", "study"])
def test_workers_end_when_their_parent_is_killed(tmp_path, program):
    import signal
    import time

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    if program == "train":
        cmd = [
            sys.executable,
            "train.py",
            "+domain=fb",
            "arch=s",
            "workers=2",
            "evolution.population=8",
            "evolution.generations=2500",
            f"hydra.run.dir={tmp_path / 'run'}",
        ]
    else:
        net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
        cmd = [
            sys.executable,
            "generalize.py",
            f"runs=[{net.parent.parent}]",
            f"out={tmp_path / 'study'}",
            "workers=2",
            "grid_steps=10",
            "episodes=3",
            "references=false",
            "progress=false",
            "episode_cache=null",
        ]
    parent = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline, workers = time.monotonic() + 180, set()
        while len(workers) < 2:  # the event: its two workers are up
            assert parent.poll() is None and time.monotonic() < deadline, "the workers never started"
            workers = {
                k
                for k in _children(parent.pid)
                if "multiprocessing" in Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace")
            }
            time.sleep(0.1)
        everyone = workers | _children(parent.pid)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30
        while any(_alive(k) for k in everyone) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = [k for k in everyone if _alive(k)]
        assert not left, f"still alive after their parent was killed: {left}"
    finally:
        if parent.poll() is None:
            os.killpg(parent.pid, signal.SIGKILL)


def _run(*args: str, cwd: Path = ROOT, timeout: int = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def test_a_study_too_large_for_memory_is_refused_with_its_estimate_before_allocating(tmp_path):
    net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
    res = _run(
        "generalize.py",
        f"runs=[{net.parent.parent}]",
        f"out={tmp_path / 'study'}",
        "grid_steps=2000",
        "references=false",
        timeout=120,
    )
    assert res.returncode != 0 and "Traceback" not in res.stderr and "MemoryError" not in res.stderr
    assert "48,000,000,000,000 episodes" in res.stderr  # 2000^4 points x 3 episodes, by hand
    assert "GB" in res.stderr and "grid_steps" in res.stderr
    assert not (tmp_path / "study").exists()


def test_a_domain_grid_too_large_for_memory_is_refused_at_training():
    from cskill.checks import check_train
    from cskill.config import ConfigError, TrainConfig

    d = load_domain("fb")
    d.parameters["gravity"].grid_steps = 1_000_000_000
    with pytest.raises(ConfigError, match=r"domain.parameters.\*.grid_steps: the study's grid would be .* GB"):
        check_train(TrainConfig(domain=d))


def _agent_blob(**algo_changes) -> dict:
    from cskill.baseline.agent_file import FORMAT
    from cskill.config import load_algo

    algo = plain(load_algo("ppo_stack"))
    algo.update(algo_changes)
    return {
        "format": FORMAT,
        "state_dict": {},
        "algo": algo,
        "domain": plain(load_domain("fb")),
        "seed": 0,
        "timesteps": 0,
    }


def test_an_agent_file_too_large_to_build_is_refused_before_building(tmp_path):
    import time

    import torch

    pytest.importorskip("stable_baselines3")
    from cskill.baseline.agent_file import AgentFileError, read_agent

    path = tmp_path / "agent.pt"
    torch.save(_agent_blob(net_arch=[200000, 200000]), path)
    start = time.monotonic()
    with pytest.raises(AgentFileError, match=r"agent.pt: its algo.net_arch: \[200000, 200000\] makes an agent"):
        read_agent(path)
    assert time.monotonic() - start < 10  # no 160 GB allocation was tried


def test_an_agent_file_missing_a_weight_names_it(tmp_path):
    import torch

    pytest.importorskip("stable_baselines3")
    from cskill.baseline import agents
    from cskill.baseline.agent_file import AgentFileError, read_agent, save_agent
    from cskill.config import load_algo
    from cskill.domain import Domain

    d, algo = Domain(load_domain("fb")), load_algo("ppo_stack")
    model = agents.new_model(d, algo, agents.make_vec_env(d, algo, 1, 0), 0)
    path = tmp_path / "agent.pt"
    save_agent(path, model.policy, algo, d.cfg, 0, 0)
    read_agent(path)  # whole: readable
    blob = torch.load(path, weights_only=True)
    dropped = sorted(blob["state_dict"])[0]
    del blob["state_dict"][dropped]
    torch.save(blob, path)
    with pytest.raises(AgentFileError, match=rf"agent.pt: its weights do not fit its policy .*{dropped}"):
        read_agent(path)


def test_the_command_line_wins_over_the_domain_file_and_every_number_is_checked(tmp_path):
    from cskill.checks import check_baseline, command_line_keys, resolve_baseline, resolve_train
    from cskill.config import BaselineConfig, ConfigError, TrainConfig, load_algo

    cfg = TrainConfig(domain=load_domain("drive"))
    cfg.evolution.population = 8  # as Hydra composes evolution.population=8
    assert resolve_train(cfg, command_line_keys(["+domain=drive", "evolution.population=8"])).evolution.population == 8
    cfg = TrainConfig(domain=load_domain("drive"))
    assert resolve_train(cfg).evolution.population == 48  # the domain file's, over the default 96
    b = BaselineConfig(domain=load_domain("fb"), algo=load_algo("ppo_stack"))
    b.algo.gamma, b.algo.ent_coef = float("nan"), float("inf")
    with pytest.raises(ConfigError) as err:
        check_baseline(resolve_baseline(b, command_line_keys(["algo.gamma=nan", "algo.ent_coef=inf"]))[0])
    assert "algo.gamma" in str(err.value) and "algo.ent_coef" in str(err.value)
    run = tmp_path / "run"
    res = _run(
        "train.py",
        "+domain=drive",
        "arch=s",
        "evolution.population=8",
        "evolution.generations=1",
        "validation_episodes=1",
        "workers=1",
        f"hydra.run.dir={run}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    import yaml

    assert yaml.safe_load((run / "config.yaml").read_text())["evolution"]["population"] == 8
    assert len(__import__("numpy").load(run / "final" / "population.npz")["X"]) == 8


@pytest.mark.parametrize("program", ["train.py", "baseline.py"])
def test_a_bad_seed_is_refused_by_name_before_any_file_is_written(tmp_path, program):
    if program == "baseline.py":
        pytest.importorskip("stable_baselines3")
    run = tmp_path / "run"
    res = _run(program, "+domain=fb", "seed=-1", f"hydra.run.dir={run}", timeout=120)
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert "seed: -1 must be an integer in [0, 2^63 - 1]" in res.stderr
    assert not run.exists() or not any(run.iterdir())


def test_study_and_evaluate_name_a_bad_seed(tmp_path, capsys):
    from cskill import evaluate

    net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
    res = _run("generalize.py", f"runs=[{net.parent.parent}]", f"out={tmp_path / 'study'}", "seed=-1", timeout=120)
    assert res.returncode != 0 and "seed: -1 must be an integer" in res.stderr
    with pytest.raises(SystemExit):
        evaluate.main([str(net.parent.parent), "--seed", "-1"])
    assert "--seed: -1 must be an integer" in capsys.readouterr().err


def test_run_paths_are_taken_literally(tmp_path, capsys):
    from cskill import evaluate
    from cskill.study.runs import find_runs

    net = _network(tmp_path / "run[1]" / "final" / "network.pt", load_domain("fb"))
    run = str(net.parent.parent)
    assert find_runs([run]) == [run]
    out = evaluate.main([run, "--episodes", "1", "--workers", "1"])
    assert list(out) == [run]
    with pytest.raises(FileNotFoundError, match="no existing path, and read as a glob pattern"):
        find_runs([str(tmp_path / "nothing[2]")])


@pytest.mark.parametrize(
    "env_id,bad",
    [("cskill/FlappyBall-v0", {"gravity": float("nan")}), ("cskill/LunarLander-v0", {"gravity": float("nan")})],
)
def test_a_refused_first_reset_leaves_the_env_usable(env_id, bad):
    import gymnasium
    import numpy as np

    import envs  # noqa: F401

    env = gymnasium.make(env_id)
    with pytest.raises(ValueError, match="gravity"):
        env.reset(seed=0, options={"params": bad})
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
    assert np.isfinite(obs).all()


@pytest.mark.parametrize("program", ["train.py", "baseline.py"])
@pytest.mark.parametrize("kind", ["unwritable", "long"])
def test_a_run_directory_that_cannot_be_made_says_so(tmp_path, program, kind):
    where = unwritable_dir(tmp_path) if kind == "unwritable" else tmp_path / ("x" * 300)
    res = _run(program, "+domain=fb", f"hydra.run.dir={where}", timeout=120)
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert ("cannot write there" if kind == "unwritable" else "more than the 255") in res.stderr


@pytest.mark.parametrize("name", ["episode.txt", "unwritable"])
def test_record_checks_its_output_before_the_rollout(tmp_path, name, monkeypatch):
    import time

    from envs import record

    out = unwritable_dir(tmp_path) / "e.gif" if name == "unwritable" else tmp_path / name
    start = time.monotonic()
    with pytest.raises(SystemExit) as err:
        record.main(["--out", str(out), "--steps", "100000"])
    assert (".gif or .mp4" if name.endswith(".txt") else "cannot be written") in str(err.value)
    assert time.monotonic() - start < 5  # no rollout was played first


def test_plot_curve_names_a_missing_or_malformed_curve(tmp_path):
    sys.path.insert(0, str(ROOT / "tools"))
    import plot_curve

    with pytest.raises(SystemExit, match="has no curve"):
        plot_curve.main([str(tmp_path / "nowhere")])
    run = tmp_path / "run"
    run.mkdir()
    (run / "curve.csv").write_text("generation,x\n0,not-a-number\n")
    (run / "config.yaml").write_text("domain: {objectives: []}\n")
    with pytest.raises(SystemExit, match="is not a readable learning curve"):
        plot_curve.main([str(run)])


def test_all_of_a_domains_range_problems_are_reported_at_once():
    from cskill.config import ConfigError
    from cskill.domain import Domain

    d = load_domain("fb")
    d.parameters["flap"].general = [-30.0, -3.0]
    d.parameters["gravity"].general = [-1.0, 13.0]
    with pytest.raises(ConfigError) as err:
        Domain(d)
    assert "'flap'" in str(err.value) and "'gravity'" in str(err.value)


_FIRST_CALL = """
import signal, numpy as np
from numba.core import serialize
from cskill.run import Interrupt, interruptible
original = serialize._numba_unpickle
def callback(*args):  # the signal arrives while a kernel is in its callback
    if isinstance(signal.getsignal(signal.SIGTERM), Interrupt):
        signal.raise_signal(signal.SIGTERM)
    return original(*args)
serialize._numba_unpickle = callback
from envs.driving import track
x, tr, pieces, counts = np.zeros(4), np.zeros(4, np.int64), np.zeros((1, 3, 8)), np.array([3])
angles = np.linspace(-1, 1, 5)
signal.signal(signal.SIGTERM, Interrupt())
try:  # the handler alone
    track.cast_rays(x, x, x, tr, pieces, counts, angles, 50.0, 5.0, np.zeros((4, 5)))
except BaseException as err:
    print("plain", type(err).__name__, str(err), repr(err.__cause__))
signal.signal(signal.SIGTERM, signal.SIG_DFL)
try:
    with interruptible():
        track.centre_offset(x, x, tr, pieces, counts, np.zeros(4))
except BaseException as err:
    print("interruptible", type(err).__name__, str(err), type(err.__cause__).__name__)
print("restored", signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
try:
    with interruptible():
        raise SystemError("not an interrupt")
except BaseException as err:
    print("other", type(err).__name__, str(err))
"""


def test_a_signal_inside_a_compiled_kernel_stops_as_ctrl_c_does(tmp_path):
    """A cached numba kernel calls back into Python (``serialize._numba_unpickle``) when a process first
    runs it. A signal whose handler raises in that callback comes out as ``SystemError``, which no caller
    catches as an interrupt (a run then dies without its checkpoint). ``interruptible`` gives it back as
    the ``KeyboardInterrupt``. A fresh interpreter, so that the kernels' first calls happen here."""
    script = tmp_path / "first_call.py"
    script.write_text(_FIRST_CALL)
    out = _run(str(script), timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    assert lines[0].startswith("plain SystemError") and "returned a result with an exception set" in lines[0]
    assert lines[0].endswith("KeyboardInterrupt('signal 15')")  # the fact the fix rests on: its cause
    assert lines[1] == "interruptible KeyboardInterrupt signal 15 SystemError"
    assert lines[2] == "restored True"  # the handlers are put back
    assert lines[3] == "other SystemError not an interrupt"  # any other SystemError stays what it is


def test_a_signal_whose_exception_python_drops_still_stops_the_block(monkeypatch):
    """A handler that raises inside a ``__del__`` has its exception printed and dropped by Python; the
    block goes on, and ``stop.check()`` (the trainers call it each generation) stops it there."""
    import signal

    from cskill.run import interruptible

    class Finalized:
        def __del__(self):
            signal.raise_signal(signal.SIGTERM)

    dropped, steps = [], []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: dropped.append(u.exc_value))  # what Python drops
    with pytest.raises(KeyboardInterrupt, match="signal 15"), interruptible() as stop:
        for step in range(3):
            stop.check()
            steps.append(step)
            if step == 0:
                Finalized()  # dropped at once: its __del__ receives the signal
    assert steps == [0]
    assert [str(e) for e in dropped] == ["signal 15"]  # Python really dropped the handler's exception


def test_a_run_signalled_inside_a_compiled_kernel_keeps_its_checkpoint_and_resumes(tmp_path):
    """The real trainer on the driving domain, whose ray casting is a numba kernel. A resumed process runs
    its kernels for the first time in its first new generation; SIGTERM arrives inside a kernel's callback
    there. The run exits as an interrupted run (130) with its finished generation kept, and the same
    command resumes it to the end."""
    run = tmp_path / "run"
    args = [
        "+domain=drive",
        "arch=s",
        "evolution.population=8",
        "domain.episodes_per_task=1",
        "workers=1",
        "log.checkpoint_every=100",
        "validation_episodes=4",
        f"hydra.run.dir={run}",
    ]
    assert _run("train.py", *args, "evolution.generations=1").returncode == 0
    hooked = tmp_path / "hooked_train.py"
    hooked.write_text(
        "import runpy, signal, sys\n"
        "from numba.core import serialize\n"
        "from cskill.run import Interrupt\n"
        "original, sent = serialize._numba_unpickle, []\n"
        "def callback(*args):\n"
        "    if not sent and isinstance(signal.getsignal(signal.SIGTERM), Interrupt):  # inside the trainer's loop\n"
        "        sent.append(1)\n"
        "        signal.raise_signal(signal.SIGTERM)\n"
        "    return original(*args)\n"
        "serialize._numba_unpickle = callback\n"
        f"sys.argv = ['train.py', *{[*args, 'evolution.generations=3']!r}]\n"
        f"runpy.run_path({str(ROOT / 'train.py')!r}, run_name='__main__')\n"
    )
    first = _run(str(hooked))
    assert first.returncode == 130, first.stderr[-3000:]
    assert "interrupted: checkpoint of generation 1" in first.stderr
    assert "SystemError" not in first.stderr
    second = _run("train.py", *args, "evolution.generations=3")
    assert second.returncode == 0, second.stderr[-3000:]
    assert "resuming at generation 1" in second.stdout
    assert json.loads((run / "final" / "summary.json").read_text())["generations"] == 3
