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

ROOT = Path(__file__).resolve().parent.parent
PROBE = "cskill_probe_module"


def _probe(tmp_path: Path) -> Path:
    """A module that leaves a marker when it is imported (what foreign code named by a file would do)."""
    (tmp_path / f"{PROBE}.py").write_text(
        "from pathlib import Path\n"
        f"Path({str(tmp_path / 'imported')!r}).write_text('yes')\n"
        "def fn(*a, **k):\n    raise SystemExit('called')\n")
    return tmp_path / "imported"


def _network(path: Path, domain) -> Path:
    import numpy as np

    d = load_domain("fb")
    n = count_params("s", 6, 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_network(path, np.zeros(n, np.float32), "s", 6, 2, domain, 0, 1, {"hits": 0.0, "pipes": 0.0})
    (path.parent / "summary.json").write_text(json.dumps({"domain": d.name, "arch": "s", "seed": 0,
                                                         "rule_met": True, "rule_met_at": 0}))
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
    return subprocess.run([sys.executable, "generalize.py", *args, f"out={out}", "grid_steps=2",
                           "episodes=1", "workers=1", "progress=false", "animate=false", "behaviour=false",
                           f"reference_cache={tmp_path / 'cache'}", "episode_cache=null"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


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
    args = [sys.executable, "generalize.py", f"runs=[{net.parent.parent}]", f"out={out}", "episodes=1", "workers=1",
            "progress=false", "animate=false", "behaviour=false", "references=false", "episode_cache=null"]
    first = subprocess.Popen([*args, "grid_steps=8"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / ".lock").exists():  # the event: the first study holds the directory
            assert first.poll() is None and time.monotonic() < deadline, "the first study never took its lock"
            time.sleep(0.05)
        second = subprocess.run([*args, "grid_steps=2"], cwd=ROOT, env=env, capture_output=True, text=True,
                                timeout=300)
        assert second.returncode != 0 and "in use by another running process" in second.stderr
        assert "out=" in second.stderr
        assert first.poll() is None  # refused while the first was still at work
    finally:
        _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err[-2000:]
    assert (out / "stats.json").exists() and (out / "report.md").exists()
    assert not (out / "INCOMPLETE").exists() and not (out / ".lock").exists()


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
        cmd = [sys.executable, "train.py", "+domain=fb", "arch=s", "workers=2", "evolution.population=8",
               "evolution.generations=2500", f"hydra.run.dir={tmp_path / 'run'}"]
    else:
        net = _network(tmp_path / "a" / "final" / "network.pt", load_domain("fb"))
        cmd = [sys.executable, "generalize.py", f"runs=[{net.parent.parent}]", f"out={tmp_path / 'study'}",
               "workers=2", "grid_steps=10", "episodes=3", "references=false", "progress=false",
               "episode_cache=null"]
    parent = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    try:
        deadline, workers = time.monotonic() + 180, set()
        while len(workers) < 2:  # the event: its two workers are up
            assert parent.poll() is None and time.monotonic() < deadline, "the workers never started"
            workers = {k for k in _children(parent.pid)
                       if "multiprocessing" in Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace")}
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
