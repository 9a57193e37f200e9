"""A non-editable install works from any directory: its configs ship inside the package, its commands run."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.e2e
def test_an_installed_cskill_trains_from_outside_the_checkout(tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(ROOT),
        ],
        check=True,
        timeout=600,
        capture_output=True,
    )
    assert (target / "cskill" / "conf" / "domain" / "fb.yaml").is_file()  # a file, not the checkout's link
    assert not (target / "cskill" / "conf").is_symlink()
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    where = subprocess.run(
        [sys.executable, "-c", "import cskill; print(cskill.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert where.startswith(str(target))  # the installed copy, not the checkout
    script = target / "bin" / "cskill-train"
    assert script.is_file()
    res = subprocess.run(
        [
            sys.executable,
            str(script),
            "+domain=fb",
            "arch=s",
            "evolution.generations=2",
            "evolution.population=8",
            "validation_episodes=2",
            "workers=1",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert (work / "runs" / "fb" / "s" / "seed0" / "final" / "network.pt").is_file()  # runs/ in the working dir
    for name in ("cskill-study", "cskill-baseline"):
        out = subprocess.run(
            [sys.executable, str(target / "bin" / name), "--help"],
            cwd=work,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert out.returncode == 0 and "Usage" in out.stdout, out.stderr[-2000:]


def test_one_python_statement_the_one_pyproject_enforces():
    import re

    import tomllib

    spec = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    low, high = re.fullmatch(r">=3\.(\d+),<3\.(\d+)", spec).groups()
    said = f"Python 3.{low} to 3.{int(high) - 1} (what `pyproject.toml` requires"
    for page in ("README.md", "docs/getting-started.md"):
        assert said in (ROOT / page).read_text(), page
