"""Checkpoints and network files: atomic writes under a real full disk, safe loading, older formats."""

import hashlib
import io
import pickle
import resource
import signal
from pathlib import Path

import numpy as np
import pytest
import torch

from cskill import checkpoint
from cskill.checkpoint import CheckpointError
from cskill.config import load_domain, plain
from cskill.network_file import NetworkFileError, load_network, read_network, save_network
from cskill.networks import count_params
from cskill.run import RunDirBusy, RunLock


def test_a_write_that_hits_the_file_size_limit_says_so_and_keeps_the_previous_checkpoint(tmp_path):
    path = tmp_path / "checkpoint.npz"
    checkpoint.write_atomic(path, checkpoint.dumps({"generation": 1}))
    old_limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the kernel then fails the write with EFBIG
    try:
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, old_limit[1]))
        with pytest.raises(CheckpointError, match="could not write the checkpoint .*the previous one is intact"):
            checkpoint.write_atomic(path, checkpoint.dumps({"generation": 2}, {"blob": np.ones(100_000)}))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)
    assert checkpoint.load(path) == ({"generation": 1}, {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.npz"]  # no temp file left


def test_temp_files_are_unique_per_writer(tmp_path, monkeypatch):
    seen = []
    real = checkpoint.os.replace
    monkeypatch.setattr(checkpoint.os, "replace", lambda a, b: (seen.append(Path(a).name), real(a, b)))
    for _ in range(2):
        checkpoint.write_atomic(tmp_path / "c.pkl", b"data")
    assert len(set(seen)) == 2 and all(str(checkpoint.os.getpid()) in s for s in seen)


def test_older_and_foreign_checkpoints_are_refused_clearly(tmp_path):
    old = tmp_path / "old.pkl"
    old.write_bytes(b"CSKILL-CKPT-1\nabc\n" + pickle.dumps({}))
    with pytest.raises(CheckpointError, match="format 1, written by another version of cskill .this one reads 4"):
        checkpoint.load(old)
    other = tmp_path / "other.pkl"
    other.write_bytes(pickle.dumps({}))
    with pytest.raises(CheckpointError, match="not a cskill checkpoint"):
        checkpoint.load(other)


def test_a_checkpoint_of_another_format_is_refused_not_continued(tmp_path):
    """A checksum-valid checkpoint of another format version (older or newer) is left untouched."""
    for version in (2, 3, 5, 12):
        payload = pickle.dumps({"generation": 3})
        old = tmp_path / f"checkpoint{version}.npz"
        data = f"CSKILL-CKPT-{version}\n".encode() + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload
        old.write_bytes(data)
        with pytest.raises(CheckpointError, match=f"format {version}, written by another version of cskill"):
            checkpoint.load(old)
        assert old.read_bytes() == data  # left untouched
    assert checkpoint.dumps({}).startswith(b"CSKILL-CKPT-4\n")


class _WritesAFile:
    """Unpickling this runs code: it writes a file (what a tampered checkpoint would do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.write_text, (Path(self.path), "ran"))


def _signed(header: bytes, payload: bytes) -> bytes:
    return header + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload  # anyone can recompute it


def test_a_tampered_checkpoint_with_a_valid_checksum_runs_no_code(tmp_path):
    marker = tmp_path / "ran.txt"
    pickle.loads(pickle.dumps(_WritesAFile(marker)))
    assert marker.exists()  # the payload does run...
    marker.unlink()
    pickled = tmp_path / "pickled.npz"  # ...but not from a checkpoint of the pickled format
    pickled.write_bytes(_signed(b"CSKILL-CKPT-3\n", pickle.dumps({"evolution": _WritesAFile(marker)})))
    with pytest.raises(CheckpointError, match="format 3, written by another version"):
        checkpoint.load(pickled)
    buf = io.BytesIO()  # nor from the current format with an object array (a pickle inside the .npz)
    np.savez(buf, __meta__=np.frombuffer(b"{}", np.uint8), evil=np.array([_WritesAFile(marker)], dtype=object))
    inside = tmp_path / "inside.npz"
    inside.write_bytes(_signed(b"CSKILL-CKPT-4\n", buf.getvalue()))
    with pytest.raises(CheckpointError, match="could not be read as a cskill checkpoint"):
        checkpoint.load(inside)
    assert not marker.exists()
    with pytest.raises(TypeError, match="only numbers"):
        checkpoint.dumps({}, {"x": np.array([object()], dtype=object)})


def test_checkpoint_data_and_arrays_round_trip(tmp_path):
    meta = {"history": [{"a": 0.1, "b": float("nan"), "n": 3}], "config": {"x": [1, "y", None]}}
    arrays = {"told": np.random.default_rng(0).random((5, 2)), "counts": np.arange(3)}
    checkpoint.write_atomic(tmp_path / "c.npz", checkpoint.dumps(meta, arrays))
    got, back = checkpoint.load(tmp_path / "c.npz")
    assert got["config"] == meta["config"] and got["history"][0]["a"] == 0.1 and np.isnan(got["history"][0]["b"])
    assert back.keys() == arrays.keys() and all(np.array_equal(back[k], arrays[k]) for k in arrays)


def test_a_second_lock_on_a_run_directory_is_refused_and_released_after(tmp_path):
    with RunLock(tmp_path):
        with pytest.raises(RunDirBusy, match="in use by another running process"):
            with RunLock(tmp_path):
                pass
    with RunLock(tmp_path):  # free again
        pass


def _saved(tmp_path, arch="s"):
    d = load_domain("fb")
    g = np.random.default_rng(0).normal(size=count_params(arch, 6, 2)).astype(np.float32)
    save_network(tmp_path / "network.pt", g, arch, 6, 2, d, 4, 17, {"hits": 1.0, "pipes": 20.0})
    return tmp_path / "network.pt", g


def test_network_files_load_with_weights_only_and_round_trip(tmp_path):
    path, g = _saved(tmp_path)
    blob = torch.load(path, weights_only=True)  # nothing but tensors and plain data
    assert blob["format"] == "cskill-network/2" and blob["domain"]["name"] == "fb"
    net = read_network(path)
    assert (net.arch, net.seed, net.generation, net.scores) == ("s", 4, 17, {"hits": 1.0, "pipes": 20.0})
    np.testing.assert_array_equal(net.genome, g)
    module = load_network(path)
    np.testing.assert_array_equal(torch.nn.utils.parameters_to_vector(module.parameters()).detach().numpy(), g)


class _Payload:
    def __reduce__(self):
        return (Path.touch, (Path(_Payload.target),))


def test_a_file_that_would_run_code_is_refused_without_running_it(tmp_path):
    _Payload.target = str(tmp_path / "pwned")
    bad = tmp_path / "network.pt"
    torch.save({"genome": torch.zeros(3), "x": _Payload()}, bad)
    with pytest.raises(NetworkFileError, match=str(bad)):
        read_network(bad)
    assert not (tmp_path / "pwned").exists()


def test_garbage_and_missing_files_name_the_file(tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00not a network at all")
    with pytest.raises(NetworkFileError, match="junk.pt is not a cskill network file"):
        read_network(junk)
    with pytest.raises(NetworkFileError, match="does not exist"):
        read_network(tmp_path / "none.pt")
    torch.save(
        {
            "format": "cskill-network/2",
            "genome": torch.zeros(5),
            "arch": "s",
            "seed": 0,
            "n_obs": 6,
            "n_act": 2,
            "domain": plain(load_domain("fb")),
        },
        tmp_path / "short.pt",
    )
    with pytest.raises(NetworkFileError, match="needs 287"):
        read_network(tmp_path / "short.pt")


def test_a_network_file_of_an_older_format_is_refused_by_name(tmp_path):
    d = plain(load_domain("fb"))
    old_domain = {
        **{k: v for k, v in d.items() if k not in ("behaviour", "metrics")},
        "obs_size": 6,
        "n_actions": 2,
        "action": "threshold",
        "max_steps": 500,
        "parameters": {n: {**p, "nominal": 1.0} for n, p in d["parameters"].items()},
        "behaviour_task": {"flap": -7.0},
    }
    g = torch.zeros(287)
    torch.save(
        {
            "state_dict": {},
            "arch": "s",
            "n_obs": 6,
            "n_act": 2,
            "genome": g,
            "scores": {"hits": 0.0},
            "domain": old_domain,
            "seed": 2,
            "generation": 9,
        },
        tmp_path / "network.pt",
    )
    with pytest.raises(NetworkFileError, match="format None, this cskill reads 'cskill-network/2'"):
        read_network(tmp_path / "network.pt")


def test_resume_compatibility_names_the_settings_that_changed():
    from cskill.run import flatten
    from cskill.trainer import is_free

    saved = flatten(
        {
            "seed": 0,
            "protocol": "paper",
            "evolution": {"generations": 10, "population": 96},
            "log": {"checkpoint_every": 5},
            "workers": 0,
        }
    )
    free = flatten(
        {
            "seed": 0,
            "protocol": "paper",
            "evolution": {"generations": 99, "population": 96},
            "log": {"checkpoint_every": 1},
            "workers": 2,
        }
    )
    checkpoint.check_compatible(saved, free, is_free)  # run length, logging and workers may change
    changed = {**free, "protocol": "fair", "evolution.population": 48}
    with pytest.raises(CheckpointError, match="evolution.population: checkpoint 96 vs now 48; protocol"):
        checkpoint.check_compatible(saved, changed, is_free)
