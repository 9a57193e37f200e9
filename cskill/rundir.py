"""One writer per run directory: an advisory lock that dies with its process."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


class RunDirBusy(RuntimeError):
    """Another live process holds the run directory."""


class RunLock:
    """``with RunLock(run_dir):`` holds ``run_dir/.lock`` (flock) for the block; a killed holder frees it.

    The lock file stays (it records the last holder's pid); only the kernel lock matters.
    """

    def __init__(self, run_dir: Path, choose: str = "hydra.run.dir", remove: bool = False):
        self.path = Path(run_dir) / ".lock"
        self.choose, self.remove = choose, remove  # the setting to change; remove the file when released
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise RunDirBusy(
                f"{self.path.parent} is in use by another running process (pid {holder}); wait for "
                f"it to finish, or choose another {self.choose}"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            if self.remove:
                self.path.unlink(missing_ok=True)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def write_config(run_dir: Path, plain: dict, hydra_files: dict[str, str]) -> None:
    """The run's resolved ``config.yaml`` and, from a Hydra launch, ``.hydra/`` (written once the directory is ours)."""
    import yaml

    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(plain, sort_keys=False))
    if hydra_files:
        (run_dir / ".hydra").mkdir(exist_ok=True)
        for name, text in hydra_files.items():
            (run_dir / ".hydra" / name).write_text(text)


def output_dir_problem(path: Path, key: str) -> str | None:
    """Why ``path`` cannot hold a run's files (None when it can): a name too long for the file system, a place
    that cannot be created or written. Checked before Hydra or a run creates anything there."""
    from cskill.checkpoint import fix_for

    path = Path(path)
    long = [p for p in path.parts if len(os.fsencode(p)) > 255]
    if long:
        return (
            f"{key}={path}: the name {long[0][:40]}... has {len(os.fsencode(long[0]))} bytes, more than the "
            "255 a file system allows; choose a shorter one"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".cskill-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        return f"{key}={path}: cannot write there ({err.strerror or err}). {fix_for(err)}"
    return None


def check_output_args(argv: list[str], default: str = "runs") -> None:
    """Exit with a one-line message when a command line's run or sweep directory cannot be written."""
    import sys

    given = [a.split("=", 1) for a in argv if a.split("=", 1)[0] in ("hydra.run.dir", "hydra.sweep.dir")]
    for key, value in given or [("the default output directory", default)]:
        if "${" in value:
            continue  # resolved by Hydra; its parent is checked as it is created
        problem = output_dir_problem(Path(value), key)
        if problem:
            sys.exit(f"error: {problem}")
