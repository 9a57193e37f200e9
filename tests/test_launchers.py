"""Sweeps through Hydra's launcher plugins give exactly the runs of a plain multirun (marked e2e)."""

import numpy as np
import pytest

from tests.test_train import TINY, train

pytestmark = pytest.mark.cluster  # the cluster tier: Ray clusters and Hydra launchers


def test_joblib_and_local_submitit_sweeps_equal_the_plain_multirun(tmp_path):
    args = ["-m", "+domain=fb", "arch=s,c", "seed=0", *TINY, "evolution.generations=2"]
    train(*args, f"hydra.sweep.dir={tmp_path / 'basic'}")
    train(*args, "hydra/launcher=joblib_local", f"hydra.sweep.dir={tmp_path / 'joblib'}")
    train(
        *args,
        "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=20",
        f"hydra.sweep.dir={tmp_path / 'submitit'}",
    )
    for job in ("fb_s_seed0", "fb_c_seed0"):
        want = np.load(tmp_path / "basic" / job / "final" / "population.npz")
        for launcher in ("joblib", "submitit"):
            got = np.load(tmp_path / launcher / job / "final" / "population.npz")
            np.testing.assert_array_equal(got["X"], want["X"], err_msg=f"{launcher} {job}")
            np.testing.assert_array_equal(got["scores"], want["scores"], err_msg=f"{launcher} {job}")
