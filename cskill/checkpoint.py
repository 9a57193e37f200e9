"""Atomic, verified checkpoints: a corrupt or mismatched one is refused and never overwritten."""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path
from typing import Any, Callable

MAGIC = b"CSKILL-CKPT-1\n"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says why and what to do."""


def dumps(state: dict[str, Any]) -> bytes:
    """The bytes of a checkpoint: header, SHA-256 of the payload, pickled state."""
    payload = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    return MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def write(path: Path, data: bytes) -> None:
    """Write checkpoint bytes atomically (temp file, fsync, rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def save(path: Path, state: dict[str, Any]) -> None:
    """Write ``state`` atomically with its checksum."""
    write(path, dumps(state))


def load(path: Path) -> dict[str, Any]:
    """Read and verify a checkpoint."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a cskill checkpoint (bad header); move it away to start afresh")
    digest, _, payload = data[len(MAGIC):].partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        raise CheckpointError(f"{path} is corrupt (checksum mismatch); it was left untouched. "
                              "Move it away to start afresh, or restore a copy")
    try:
        return pickle.loads(payload)
    except Exception as err:  # a checksum-valid file from an incompatible version
        raise CheckpointError(f"{path} could not be unpickled ({err}); it was left untouched")


def check_compatible(saved: dict[str, Any], current: dict[str, Any], free: Callable[[str], bool]) -> None:
    """Refuse to resume when any setting for which ``free(key)`` is False differs."""
    diffs = sorted(k for k in set(saved) | set(current) if not free(k) and saved.get(k) != current.get(k))
    if diffs:
        detail = "; ".join(f"{k}: checkpoint {saved.get(k)!r} vs now {current.get(k)!r}" for k in diffs[:5])
        raise CheckpointError(f"the checkpoint in this run directory was made with other settings ({detail}). "
                              "Use another hydra.run.dir, or the checkpoint's settings")
