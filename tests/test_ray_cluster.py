"""train.py on a Ray cluster of its own (`ray start --head --block` on loopback) that goes away mid-run."""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")
pytestmark = pytest.mark.cluster  # the cluster tier: Ray clusters and Hydra launchers
ROOT = Path(__file__).resolve().parent.parent


def test_training_on_ray_stops_with_a_message_and_a_checkpoint_when_the_cluster_goes(tmp_path):
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_ADDRESS": ""}  # loopback only
    ray_bin = os.path.join(os.path.dirname(sys.executable), "ray")
    head = subprocess.Popen(
        [
            ray_bin,
            "start",
            "--head",
            "--block",
            "--port=6399",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    run = tmp_path / "run"
    proc = None
    try:
        deadline = time.time() + 120  # the head answers on its port once its GCS is up (10-20 s here)
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", 6399), timeout=1.0).close()
                break
            except OSError:
                time.sleep(0.5)
        while time.time() < deadline:  # the event: the raylet has registered with the GCS (just after it is up)
            status = subprocess.run(
                [ray_bin, "status", "--address", "127.0.0.1:6399"],
                capture_output=True,
                text=True,
                env=env,
            )
            if status.returncode == 0 and "node_" in status.stdout:
                break
            time.sleep(0.5)
        proc = subprocess.Popen(
            [
                sys.executable,
                "train.py",
                "+domain=fb",
                "arch=s",
                "evolution.population=8",
                "domain.episodes_per_task=1",
                "evolution.generations=100000",
                "evaluator=ray",
                "evaluator.address=127.0.0.1:6399",
                "log.checkpoint_every=1000",
                f"hydra.run.dir={run}",
            ],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        deadline = time.time() + 240
        while not (run / "tables" / "gen_00002.npz").exists() and time.time() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert (run / "tables" / "gen_00002.npz").exists(), proc.communicate(timeout=10)
    finally:
        os.killpg(head.pid, signal.SIGKILL)  # the whole cluster: head, GCS, raylet, workers
        head.wait()
        stale = Path("/tmp/ray/ray_current_cluster")  # `ray start` wrote it; nobody stopped the cluster cleanly
        if stale.exists() and stale.read_text().strip().endswith(":6399"):
            stale.unlink()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode != 0 and "Traceback" not in err and not (run / "final").exists(), err
    # usually our own message; when Ray's core notices the dead raylet first it ends the process itself, silently
    assert "evaluation failed" in err or err.strip() == "", err
    # either way every finished generation is in the checkpoint (with evaluator=ray each one is saved)
    from cskill import checkpoint

    saved = len(checkpoint.load(run / "checkpoint.npz")[0]["history"])
    tables = len(list((run / "tables").glob("*.npz")))
    assert tables >= 3 and saved in (tables, tables - 1)  # at most the generation being written when it died
