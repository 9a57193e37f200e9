"""The run machinery both trainers share: the life of a run (:class:`RunSkeleton`: checkpoint, lock, config,
rounds, signals, progress, final files and its one summary), one writer per run directory, learning curves,
validation on fresh episodes, the code's version, and the output-directory checks of the commands."""

from __future__ import annotations

import contextlib
import csv
import fcntl
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

from cskill import streams
from cskill.config import Sampling
from cskill.domain import Domain, TaskSet
from cskill.evaluation import Evaluator, PlayerSpec
from cskill.summary import RunSummary


class RunDirBusy(RuntimeError):
    """Another live process holds the run directory."""


class RunLock:
    """``with RunLock(run_dir):`` holds ``run_dir/.lock`` (flock) for the block; a killed holder frees it.

    The lock file stays (it records the last holder's pid); only the kernel lock matters. Removing it on release
    would let a third process lock a new file while a second still holds the old one. A directory that holds a
    symlink is refused before anything is written (a received run directory could point a writer elsewhere).
    """

    def __init__(self, run_dir: Path, choose: str = "hydra.run.dir"):
        self.path = Path(run_dir) / ".lock"
        self.choose = choose  # the setting to change
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        from cskill.trust import refuse_symlinks

        self.path.parent.mkdir(parents=True, exist_ok=True)
        refuse_symlinks(self.path.parent)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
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
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def write_config(run_dir: Path, plain: dict, hydra_files: dict[str, str]) -> None:
    """The run's resolved ``config.yaml`` and, from a Hydra launch, ``.hydra/`` (written once the directory is ours)."""
    import yaml

    from cskill.checkpoint import write_text_atomic

    run_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(run_dir / "config.yaml", yaml.safe_dump(plain, sort_keys=False), what="run config")
    if hydra_files:
        (run_dir / ".hydra").mkdir(exist_ok=True)
        for name, text in hydra_files.items():
            write_text_atomic(run_dir / ".hydra" / name, text, what="Hydra record")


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


def flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.update(flatten(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


class Interrupt:
    """The signal handler of :func:`interruptible`: it raises ``KeyboardInterrupt`` and remembers the signal.

    Python cannot always deliver that exception. Raised in a ``__del__`` or a weakref callback, it is
    printed ("Exception ignored in ...") and dropped. :meth:`check`, called between steps, raises it again.
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum, frame):
        self.signum = signum
        raise KeyboardInterrupt(f"signal {signum}")

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if a signal came and its exception was lost."""
        if self.signum is not None:
            raise KeyboardInterrupt(f"signal {self.signum}")


def as_interrupt(err: BaseException) -> KeyboardInterrupt | None:
    """The ``KeyboardInterrupt`` behind ``err``: ``err`` itself, or the one that caused it.

    A Ctrl-C or SIGTERM can arrive while a compiled kernel (numba) is calling back into Python. The
    ``KeyboardInterrupt`` is then raised in that callback, the kernel returns with the exception set, and
    Python reports a ``SystemError`` ("... returned a result with an exception set") caused by it.
    """
    seen: BaseException | None = err
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


@contextlib.contextmanager
def interruptible():
    """``with interruptible() as stop:`` makes SIGTERM and Ctrl-C stop the block with ``KeyboardInterrupt``,
    whichever code the signal lands in. The block calls ``stop.check()`` between its steps.

    A ``SystemError`` that an interrupt caused (see :func:`as_interrupt`) becomes the ``KeyboardInterrupt``.
    Callers that catch ``KeyboardInterrupt`` therefore keep their finished work. Outside the main thread
    (where Python takes no handlers) the block runs as it is.
    """
    stop = Interrupt()
    signals = (signal.SIGTERM, signal.SIGINT)
    main = threading.current_thread() is threading.main_thread()
    previous = [signal.signal(s, stop) for s in signals] if main else []
    try:
        yield stop
    except SystemError as err:
        cause = as_interrupt(err)
        if cause is None:
            raise
        raise KeyboardInterrupt(*cause.args) from err
    finally:
        for s, handler in zip(signals, previous):
            signal.signal(s, handler)


def validation_tasks(d: Domain, seed: int, episodes: int, sampling: Sampling) -> TaskSet:
    """The run's validation episodes: at least ``episodes`` fresh training-range episodes from the validation
    stream of the run's seed (the same for every network validated with that seed)."""
    return d.validation_tasks(streams.rng(streams.validation(seed)), episodes, sampling)


def validate(
    d: Domain, evaluator: Evaluator, players: PlayerSpec, seed: int, episodes: int, sampling: Sampling
) -> dict[str, Any]:
    """A final network or agent (``players``: one individual) on fresh training-range episodes drawn as in
    training (new seeds, the validation stream of the run's seed)."""
    tasks = validation_tasks(d, seed, episodes, sampling)
    table = evaluator.evaluate(players, tasks)
    means = d.scores(table, 1)[0]
    cols = {name: table[f"f{j}"] for j, name in enumerate(d.obj_names)}
    cols.update({m: table[m] for m in d.metric_names})
    cols = {k: v.reshape(-1, d.n_variants).sum(1) for k, v in cols.items()}  # per drawn episode: its plays summed
    return {
        "episodes": int(len(table["f0"])),
        "seed_stream": streams.validation(seed),
        "env_steps": int(table["length"].sum()),
        "scores": {k: {"mean": float(v.mean()), "median": float(np.median(v))} for k, v in cols.items()},
        "is_safe": bool(d.safe(means[None])[0]),
        "meets_stop": bool(d.meets_stop(means[None])[0]),
    }


def code_version() -> dict[str, Any]:
    """The package version and, in a git checkout, the commit and whether the tree had changes."""
    import subprocess
    from importlib.metadata import PackageNotFoundError, version

    try:
        out = {"version": version("cskill")}
    except PackageNotFoundError:
        out = {"version": None}
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        if head.returncode == 0:
            out.update(git=head.stdout.strip(), dirty=bool(dirty.stdout.strip()))
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def write_curve(path: Path, history: list[dict]) -> None:
    """The per-generation numbers as a small CSV (a learning curve), written atomically."""
    import io

    from cskill.checkpoint import write_text_atomic

    if not history:
        return
    keys = list(history[0])
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow([k.replace("/", "_") for k in keys])
    for h in history:
        w.writerow([h.get(k) if not isinstance(h.get(k), float) else f"{h[k]:.6g}" for k in keys])
    write_text_atomic(Path(path), buf.getvalue(), what="learning curve")


class Progress:
    """A bar on a terminal; a plain line every ``every`` rounds (and at the last) when output is a file; nothing
    when ``enabled`` is off. ``update(position, scores)`` after each round, ``position`` counted in ``unit``."""

    def __init__(self, label: str, total: int, start: int, unit: str, enabled: bool, every: int = 1):
        self.label, self.total, self.unit, self.every, self.last = label, total, unit, max(int(every), 1), start
        tty = sys.stderr.isatty()
        self.bar = None
        if enabled and tty:
            from tqdm import tqdm

            short = "gen" if unit == "generation" else "step"
            self.bar = tqdm(
                total=total, initial=start, desc=label, unit=short, unit_scale=short == "step", dynamic_ncols=True
            )
        self.lines = enabled and not tty

    def update(self, position: int, scores: dict[str, float], prefix: str = "", note: str = "") -> None:
        shown = {k: round(v, 3) for k, v in scores.items()}
        if self.bar is not None:
            self.bar.set_postfix(shown)
            self.bar.update(position - self.last)
        elif self.lines and ((position - 1) % self.every == 0 or position == self.total):
            text = ", ".join(f"{k} {v}" for k, v in shown.items())
            print(f"{self.label} {self.unit} {position}/{self.total}: {prefix}{text}{note}", flush=True)
        self.last = position

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class RunSkeleton:
    """The life of a training run, the same for an evolved run and a baseline.

    :meth:`run`: the checkpoint is read and the env checked before anything is written; the run directory is
    then locked (one writer) for the whole run, a killed writer's temp files removed, and the config written.
    Rounds (a generation, or a round of env steps) follow until the run is done, each saved when due; SIGTERM
    and Ctrl-C stop it between rounds or inside one, and what is finished is kept before the interrupt goes on
    up. Then the final files, and the run's one summary (``final/summary.json``, :class:`RunSummary`) and
    learning curve (``final/curve.csv``).

    A trainer sets ``run_dir``, ``plain`` (its config as plain data), ``hydra_files``, ``domain``, ``seed``,
    ``label`` and ``unit``, and gives the hooks: ``_read_checkpoint``, ``_resuming``, ``_start``, ``_done``,
    ``_round``, ``_save_due``, ``_save``, ``_keep``, ``_finish`` and optionally ``_drain`` and ``_close``.
    """

    resume_hint = "run the same command again to resume"  # a sweep's command line sets its own
    stops_on: tuple[type[BaseException], ...] = (KeyboardInterrupt,)  # what ends the rounds, keeping their work
    temp_folders: tuple[str, ...] = (".", "final")  # where a killed writer may have left its temp files

    def run(self) -> RunSummary:
        """Train to the run's end (its budget, or its stopping rule); write and return its summary."""
        state = self._read_checkpoint()
        self.domain.check_env(self.seed)  # the env plays as its domain says, before a write
        with RunLock(self.run_dir):
            self._remove_stale_temp_files()
            write_config(self.run_dir, self.plain, self.hydra_files)
            resuming = self._resuming(state)
            print(
                f"run directory: {self.run_dir}  ({self.label}, {resuming or 'new run'}; {self.resume_hint})",
                flush=True,
            )
            self._start(state)
            interrupted = True
            try:
                self._rounds()
                interrupted = False
                summary, curve = self._finish()
                final = self.run_dir / "final"
                summary.write(final / "summary.json")
                write_curve(final / "curve.csv", curve)
                return summary
            finally:
                self._close(interrupted)

    def _remove_stale_temp_files(self) -> None:
        """Temp files of a writer that was killed mid-write (SIGKILL, power cut): ours now, as we hold the lock."""
        for name in self.temp_folders:
            for tmp in (self.run_dir / name).glob(".*.tmp*"):
                if tmp.is_file() and not tmp.is_symlink():
                    tmp.unlink(missing_ok=True)

    def _rounds(self) -> None:
        progress = self._progress()
        try:
            with interruptible() as stop:  # SIGTERM stops as Ctrl-C does, wherever it lands
                while not self._done():
                    stop.check()  # a signal whose exception Python had to drop
                    position, scores = self._round()
                    if self._save_due():
                        self._save()
                    self._report(progress, position, scores)
                self._drain()
        except self.stops_on as err:
            print(f"\n{self._keep(err)}", file=sys.stderr)
            raise
        finally:
            progress.close()

    def _report(self, progress: Progress, position: int, scores: dict[str, float]) -> None:
        progress.update(position, scores)

    def _drain(self) -> None:
        """After the last round: wait for its files (a trainer that writes them on another thread)."""

    def _close(self, interrupted: bool) -> None:
        """Free the run's resources (evaluators, envs, logs), on its end or its interruption."""
