"""Atomic, verified checkpoints that carry no code: a corrupt or mismatched one is refused and never overwritten.

A checkpoint is a header, the SHA-256 of the payload and the payload: an ``.npz``
archive of plain arrays (numbers only) with the state's plain data (dicts, lists,
strings, numbers) as one JSON document among them. It is read with
``numpy.load(allow_pickle=False)`` and ``json.loads``, so a file, even one whose
checksum an attacker recomputed, can hand the loader numbers and strings but never
an object to build or a function to call. The SHA-256 catches damage, not tampering.
It is written to a temp file unique to its writer, fsynced and renamed over the old
one, so a crash or a full disk leaves the previous checkpoint intact.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

MAGIC = b"CSKILL-CKPT-4\n"  # the format's version: a run continues only from a checkpoint of its own format
_HEADER = re.compile(rb"CSKILL-CKPT-(\d{1,6})\n")
_META = "__meta__"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used or written; the message says why and what to do."""


def dumps(meta: dict[str, Any], arrays: dict[str, np.ndarray] | None = None) -> bytes:
    """The bytes of a checkpoint: header, SHA-256 of the payload, and the payload (``meta`` as JSON, the arrays
    as numbers: object arrays are refused)."""
    arrays = dict(arrays or {})
    if _META in arrays:
        raise ValueError(f"{_META!r} is reserved")
    for name, a in arrays.items():
        if np.asarray(a).dtype.hasobject:
            raise TypeError(f"checkpoint array {name!r} holds Python objects; only numbers can be saved")
    buf = io.BytesIO()
    np.savez(buf, **{_META: np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}, **arrays)
    payload = buf.getvalue()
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
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        kept = "the previous one is intact" if path.exists() else "there was none before"
        raise CheckpointError(
            f"could not write the {what} {path} ({err.strerror or err}); {kept}. {fix_for(err)}"
        ) from err


def write_text_atomic(path: Path, text: str, what: str = "file") -> None:
    """:func:`write_atomic` for text (UTF-8)."""
    write_atomic(path, text.encode(), what=what)


def savez_atomic(path: Path, what: str = "array file", **arrays) -> None:
    """``np.savez_compressed`` to ``path`` atomically: a full disk leaves the previous file, never half of one."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomic(path, buf.getvalue(), what=what)


def savefig_atomic(fig, path: Path, what: str = "figure", **kw) -> None:
    """A matplotlib figure saved atomically (its format from the path's suffix)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", **kw)
    write_atomic(path, buf.getvalue(), what=what)


def fix_for(err: OSError) -> str:
    """What to do about a failed write, by its cause."""
    import errno

    if err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return "Free some disk space and run the same command again to resume"
    if err.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "The directory is not writable: choose another (hydra.run.dir=... or out=...) or fix its permissions"
    if err.errno == errno.ENAMETOOLONG:
        return "A file or directory name is too long for the file system: choose a shorter one"
    if err.errno == errno.ENOENT:
        return "Its directory does not exist"
    return "Check the directory and run the same command again"


def load(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and verify a checkpoint: (its plain data, its arrays). Nothing in the file is executed."""
    data = Path(path).read_bytes()
    other = _HEADER.match(data)
    if other is not None and not data.startswith(MAGIC):
        raise CheckpointError(
            f"{path} is a checkpoint of format {int(other.group(1))}, written by another version of cskill (this "
            f"one reads {int(MAGIC[12:-1])}); it was left untouched. Finish that run with the cskill that "
            "wrote it, or move the file away to start afresh"
        )
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a cskill checkpoint (bad header); move it away to start afresh")
    digest, _, payload = data[len(MAGIC) :].partition(b"\n")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        raise CheckpointError(
            f"{path} is corrupt (checksum mismatch); it was left untouched. "
            "Move it away to start afresh, or restore a copy"
        )
    _refuse_inflation(path, payload)
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(arrays.pop(_META).tobytes().decode())
        if not isinstance(meta, dict):
            raise ValueError("its data is not a mapping")
    except Exception as err:  # a checksum-valid file that is not ours (or from an incompatible version)
        raise CheckpointError(
            f"{path} could not be read as a cskill checkpoint ({type(err).__name__}: {err}); "
            "it was left untouched. Move it away to start afresh"
        ) from None
    return meta, arrays


def _refuse_inflation(path: Path, payload: bytes) -> None:
    """A checkpoint's arrays are stored, never compressed (``np.savez``): a member that is compressed or claims
    more bytes than the file holds (a small file that would inflate to gigabytes) is refused before it is read."""
    import zipfile

    try:
        with zipfile.ZipFile(io.BytesIO(payload)) as z:
            members = z.infolist()
    except zipfile.BadZipFile as err:
        raise CheckpointError(f"{path} could not be read as a cskill checkpoint ({err}); move it away") from None
    total = sum(m.file_size for m in members)
    if any(m.compress_type != zipfile.ZIP_STORED for m in members) or total > len(payload):
        raise CheckpointError(
            f"{path} holds compressed or oversized arrays ({total:,} bytes in a {len(payload):,}-byte file), which "
            "cskill never writes; it was left untouched. Move it away to start afresh"
        )


def check_compatible(saved: dict[str, Any], current: dict[str, Any], free: Callable[[str], bool]) -> None:
    """Refuse to resume when any setting for which ``free(key)`` is False differs."""
    diffs = sorted(k for k in set(saved) | set(current) if not free(k) and saved.get(k) != current.get(k))
    if diffs:
        detail = "; ".join(f"{k}: checkpoint {saved.get(k)!r} vs now {current.get(k)!r}" for k in diffs[:5])
        raise CheckpointError(
            f"the checkpoint in this run directory was made with other settings ({detail}). "
            "Use another hydra.run.dir, or the checkpoint's settings"
        )
