"""Each network's table of a study's episodes, kept on disk: an interrupted study resumes, a new run joins cheaply.

A study plays every network on the same test episodes (LunarLander's full grid: 24,000
episodes per network, minutes each). ``evaluate_networks`` stores each network's part of
the table in ``episode_cache`` as soon as it is played, under a key of everything that
decides those episodes:

- the network itself (architecture and genome, or a baseline agent's algorithm and weights);
- the study's domain (its whole resolved config) and its episodes (parameters, seeds, options);
- the code that plays them (a hash of the source files of the env's package and of cskill's
  rollout engine, network and baseline player) and the versions of every installed
  distribution (the simulators and numeric libraries among them).

So a study stopped by a session's end, a Ctrl-C or a crash plays again only the networks it
had not finished, and a study with one more run (a new seed, a baseline) plays only that
run. Any change to that code or to an installed package misses the cache (it is conservative:
an edit or an upgrade that changes no episode also misses it). ``episode_cache=null`` turns it off.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import io
import json
from pathlib import Path

import numpy as np

from cskill.config import plain
from cskill.domain import Domain, TaskSet
from cskill.evaluation import Table

VERSION = 1  # of the stored tables' layout
PLAYING_MODULES = (
    "cskill.evaluation",
    "cskill.fused",
    "cskill.networks",
    "cskill.domain",
    "cskill.baseline.agents",
    "cskill.baseline.agent_file",
)


def tasks_digest(h, tasks: TaskSet) -> None:
    """Feed a task set's episodes (parameters, seeds, options) into the hash ``h``."""
    for arr in (tasks.params, tasks.seeds, *[tasks.options[k] for k in sorted(tasks.options)]):
        h.update(np.ascontiguousarray(arr).tobytes())


def _sources(module_name: str) -> list[Path]:
    """The source files of a module, or of every module in its package when it is one (found, not imported:
    the baseline player's module needs the optional baseline libraries)."""
    spec = importlib.util.find_spec(module_name)
    if spec is None or spec.origin is None:
        return []
    path = Path(spec.origin)
    return sorted(path.parent.rglob("*.py")) if path.name == "__init__.py" else [path]


def _env_packages(domain: Domain) -> list[str]:
    """The top-level packages of the domain's env (its single and vector entry points)."""
    import gymnasium

    spec = gymnasium.spec(domain.cfg.env_id)
    points = [spec.entry_point, getattr(spec, "vector_entry_point", None)]
    return sorted({p.split(":")[0].split(".")[0] for p in points if isinstance(p, str)})


def _installed() -> list[str]:
    """Every installed distribution with its version (the simulators and numeric libraries among them)."""
    return sorted({f"{d.metadata['Name']}=={d.version}" for d in importlib.metadata.distributions()})


def code_fingerprint(domain: Domain) -> str:
    """A hash of the code and libraries that turn a network and an episode's seed and parameters into scores."""
    h = hashlib.sha256()
    files = sorted({f for m in (*_env_packages(domain), *PLAYING_MODULES) for f in _sources(m)})
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(json.dumps(_installed()).encode())
    return h.hexdigest()


def _network_digest(h, net) -> None:
    if net.kind == "evolved":
        h.update(json.dumps(["network", net.arch, int(net.n_obs), int(net.n_act)]).encode())
        h.update(np.ascontiguousarray(net.genome, dtype=np.float32).tobytes())
    else:  # a baseline agent
        h.update(json.dumps(["agent", net.arch, plain(net.algo)], sort_keys=True, default=str).encode())
        for k in sorted(net.state_dict):
            h.update(k.encode())
            h.update(net.state_dict[k].detach().cpu().contiguous().numpy().tobytes())


def key(net, domain: Domain, tasks: TaskSet, fingerprint: str) -> str:
    """The cache key of one network's episodes: the network, the domain, the episodes and the code."""
    h = hashlib.sha256()
    h.update(
        json.dumps([VERSION, fingerprint, plain(domain.cfg), list(tasks.names)], sort_keys=True, default=str).encode()
    )
    tasks_digest(h, tasks)
    _network_digest(h, net)
    return h.hexdigest()[:24]


def path_of(cache_dir: Path, domain: Domain, net, k: str) -> Path:
    return Path(cache_dir) / f"{domain.name}_{net.arch}_seed{net.seed}_{k}.npz"


DIGEST = "_digest"  # an entry's SHA-256 of its key and its columns: an entry is used only when it matches


def content_digest(k: str, table: Table) -> np.ndarray:
    """The digest an entry of key ``k`` holding ``table`` carries (each column's name, dtype, shape and bytes)."""
    h = hashlib.sha256(k.encode())
    for name in sorted(table):
        a = np.ascontiguousarray(table[name])
        h.update(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8).copy()


def load(path: Path, n_rows: int, k: str, columns: tuple[str, ...] = ("f0", "f1"), warn=print) -> Table | None:
    """A stored table, or None when there is none; an entry that is unreadable, of the wrong size, without the
    columns ``columns`` or whose digest does not match its key and content is played again (and overwritten),
    with a one-line warning."""
    if not path.exists():
        return None
    problem = None
    try:
        with np.load(path, allow_pickle=False) as z:
            table = {name: z[name] for name in z.files}
    except Exception as err:  # a truncated or foreign file: play the network again
        table, problem = {}, f"unreadable ({type(err).__name__})"
    digest = table.pop(DIGEST, None)
    if problem is None:
        missing = [c for c in columns if c not in table]
        if missing:
            problem = f"no column {missing[0]}"
        elif any(v.ndim != 1 or len(v) != n_rows or v.dtype.kind not in "biuf" for v in table.values()):
            problem = f"not {n_rows} numeric rows per column"
        elif digest is None or not np.array_equal(digest, content_digest(k, table)):
            problem = "its digest does not match its key and content"
    if problem is not None:
        if warn:
            warn(f"warning: cache entry {path}: {problem}; its episodes are played again")
        return None
    return table


def save(path: Path, table: Table, k: str) -> None:
    """Write a table with its digest atomically (a reader never sees half a file)."""
    from cskill.checkpoint import write_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, **table, **{DIGEST: content_digest(k, table)})
    write_atomic(path, buf.getvalue(), what="episode cache entry")
