"""Atomic, verified checkpoints: a corrupt or mismatched one is refused and never overwritten.

A checkpoint is a header, the SHA-256 of the payload and the pickled state. It is
written to a temp file unique to its writer, fsynced and renamed over the old one,
so a crash or a full disk leaves the previous checkpoint intact.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

MAGIC = b"CSKILL-CKPT-3\n"
_OLDER = (b"CSKILL-CKPT-1\n",)
# version 2: written before the default experiment became the authors' (an env's default game, DEAP's SBX swap)
_BEFORE_AUTHORS = (b"CSKILL-CKPT-2\n",)


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used or written; the message says why and what to do."""


def dumps(state: dict[str, Any]) -> bytes:
    """The bytes of a checkpoint: header, SHA-256 of the payload, pickled state."""
    payload = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    return MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def write_atomic(path: Path, data: bytes, what: str = "checkpoint") -> None:
    """Write bytes atomically through a temp file of this writer; on failure, say so and leave no temp file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        kept = "the previous one is intact" if path.exists() else "there was none before"
        raise CheckpointError(f"could not write the {what} {path} ({err.strerror or err}); {kept}. "
                              "Free some disk space and run the same command again to resume") from err


def load(path: Path) -> dict[str, Any]:
    """Read and verify a checkpoint."""
    data = Path(path).read_bytes()
    if data.startswith(_OLDER):
        raise CheckpointError(f"{path} was written by an older cskill whose checkpoints this version cannot "
                              "resume; it was left untouched. Finish that run with the older version, or move "
                              "the file away to start afresh")
    if data.startswith(_BEFORE_AUTHORS):
        raise CheckpointError(f"{path} was written before the experiment changed: the default game of the first "
                              "domain is now the authors' own (see its env's 'rules'), and SBX swaps each crossed "
                              "gene's children as DEAP does, in every mating. A run cannot be "
                              "continued across that change, so it was left untouched: finish it with the older "
                              "cskill, or move the run directory away and start afresh")
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a cskill checkpoint (bad header); move it away to start afresh")
    digest, _, payload = data[len(MAGIC):].partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        raise CheckpointError(f"{path} is corrupt (checksum mismatch); it was left untouched. "
                              "Move it away to start afresh, or restore a copy")
    try:
        return pickle.loads(payload)
    except Exception as err:  # a checksum-valid file from an incompatible version
        raise CheckpointError(f"{path} could not be unpickled ({err}); it was left untouched") from None


def check_compatible(saved: dict[str, Any], current: dict[str, Any], free: Callable[[str], bool]) -> None:
    """Refuse to resume when any setting for which ``free(key)`` is False differs."""
    diffs = sorted(k for k in set(saved) | set(current) if not free(k) and saved.get(k) != current.get(k))
    if diffs:
        detail = "; ".join(f"{k}: checkpoint {saved.get(k)!r} vs now {current.get(k)!r}" for k in diffs[:5])
        raise CheckpointError(f"the checkpoint in this run directory was made with other settings ({detail}). "
                              "Use another hydra.run.dir, or the checkpoint's settings")
