"""Final networks on disk: tensors plus plain metadata, loadable with ``torch.load(weights_only=True)``.

A ``network.pt`` holds the genome and the module's ``state_dict`` (tensors), the
architecture, sizes, the domain config (plain dicts, lists, strings, numbers), the
seed, the generation and the scores. Nothing in it runs code when loaded; anything
that is not such a file, or a file of another format version, is refused with a message
naming it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch

from cskill.checkpoint import write_atomic
from cskill.config import DomainConfig, available, plain
from cskill.networks import ContextSkillNet, count_params, genome_to_module
from cskill.summary import RunSummary
from cskill.trust import closed_name, typed_from_file

if TYPE_CHECKING:
    from cskill.evaluation.engine import Genomes, PlayerSpec

FORMAT = "cskill-network/2"


class NetworkFileError(ValueError):
    """A file that is not a readable cskill network; the message names it."""


class TrainedPolicy(Protocol):
    """What a study, an evaluation or a recording needs of a trained policy, evolved or a baseline: its run, its
    group (``arch``: an architecture, or a baseline's algo name), seed, domain, run summary, a label, its kind,
    and what the rollout engine plays (:meth:`players`). :func:`read_final` reads either from a run."""

    run: str
    arch: str
    seed: int
    domain: DomainConfig
    summary: RunSummary | None
    kind: str  # "evolved" or "baseline"
    ablation: str  # a study's name for the training protocol its run ablates ("": the paper's)

    @property
    def family(self) -> str: ...  # arch, or arch@ablation: its group in a study

    @property
    def label(self) -> str: ...

    def players(self) -> PlayerSpec: ...


@dataclass
class Network:
    """A frozen final network of one run, with where it came from (a :class:`TrainedPolicy`)."""

    kind = "evolved"

    run: str
    arch: str
    seed: int
    genome: np.ndarray
    domain: DomainConfig
    n_obs: int
    n_act: int
    scores: dict[str, float] = field(default_factory=dict)
    generation: int = 0
    summary: RunSummary | None = None  # the run's final/summary.json, when there is one
    ablation: str = ""  # the study's name for the training protocol its run ablates ("": the paper's)

    @property
    def family(self) -> str:
        """Its architecture, and the ablation it was trained under: ``cs``, ``cs@public``."""
        return f"{self.arch}@{self.ablation}" if self.ablation else self.arch

    @property
    def label(self) -> str:
        return f"{self.family}/seed{self.seed}"

    def module(self) -> ContextSkillNet:
        """The network as a plain ``nn.Module``."""
        return genome_to_module(self.genome, self.arch, self.n_obs, self.n_act)

    def players(self) -> Genomes:
        """What the rollout engine plays: this network, as one individual of its architecture."""
        from cskill.evaluation.engine import Genomes

        return Genomes(self.arch, self.genome[None])


def save_network(
    path: Path,
    genome: np.ndarray,
    arch: str,
    n_obs: int,
    n_act: int,
    domain: DomainConfig,
    seed: int,
    generation: int,
    scores: dict[str, float],
) -> None:
    """Write a network file atomically."""
    net = genome_to_module(genome, arch, n_obs, n_act)
    blob = {
        "format": FORMAT,
        "genome": torch.as_tensor(genome, dtype=torch.float32).clone(),
        "state_dict": net.state_dict(),
        "arch": arch,
        "n_obs": int(n_obs),
        "n_act": int(n_act),
        "domain": plain(domain),
        "seed": int(seed),
        "generation": int(generation),
        "scores": {k: float(v) for k, v in scores.items()},
    }
    buf = io.BytesIO()
    torch.save(blob, buf)
    write_atomic(Path(path), buf.getvalue(), what="network file")


def read_network(path: Path, run: str | None = None, summary: RunSummary | None = None) -> Network:
    """Read a network file (never running code from it); :class:`NetworkFileError` names a bad one."""
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise NetworkFileError(f"{path} does not exist: is {path.parent.parent} a finished training run?") from None
    except Exception as err:  # an unpickling error, a zip error, anything that is not our format
        raise NetworkFileError(
            f"{path} is not a cskill network file (it cannot be read safely: "
            f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})"
        ) from None
    try:
        if not isinstance(blob, dict) or not isinstance(blob.get("genome"), torch.Tensor):
            raise KeyError("genome")
        if blob.get("format") != FORMAT:
            raise KeyError(
                f"format {blob.get('format')!r}, this cskill reads {FORMAT!r} (write it again with the "
                "cskill that made it, or train anew)"
            )
        domain = blob["domain"]
        net = Network(
            str(run if run is not None else path.parent.parent),
            str(blob["arch"]),
            int(blob["seed"]),
            blob["genome"].numpy().astype(np.float32),
            typed_from_file(DomainConfig, domain, str(path)),
            int(blob["n_obs"]),
            int(blob["n_act"]),
            dict(blob.get("scores", {})),
            int(blob.get("generation", 0)),
            summary,
        )
        need = count_params(net.arch, net.n_obs, net.n_act)
    except Exception as err:
        raise NetworkFileError(f"{path} is not a readable cskill network ({type(err).__name__}: {err})") from None
    if net.genome.shape != (need,) or not np.isfinite(net.genome).all():
        raise NetworkFileError(
            f"{path}: its genome has shape {net.genome.shape} (architecture {net.arch!r} needs "
            f"{need}) or non-finite genes"
        )
    try:  # names from the file pick installed things only: a domain by its name, never a path
        closed_name(net.domain.name, available("domain"), "domain.name", str(path))
    except ValueError as err:
        raise NetworkFileError(str(err)) from None
    _check_state_dict(path, net, blob.get("state_dict"))
    return net


def _check_state_dict(path: Path, net: Network, state_dict) -> None:
    """The file's ``state_dict`` must be its genome's module, tensor for tensor (only the genome is played: a file
    whose two disagree is not what it says it is)."""
    want = genome_to_module(net.genome, net.arch, net.n_obs, net.n_act).state_dict()
    if not isinstance(state_dict, dict) or set(state_dict) != set(want):
        got = sorted(state_dict)[:4] if isinstance(state_dict, dict) else type(state_dict).__name__
        raise NetworkFileError(f"{path}: its state_dict ({got}) is not the module of its genome ({sorted(want)[:4]})")
    for k, v in want.items():
        other = state_dict[k]
        if not isinstance(other, torch.Tensor) or other.shape != v.shape or not torch.equal(other.to(v.dtype), v):
            raise NetworkFileError(f"{path}: its state_dict's {k} differs from its genome's; the file is refused")


def load_network(path: str | Path) -> ContextSkillNet:
    """Load a saved final network as a plain ``nn.Module`` (``ContextSkillNet``)."""
    return read_network(Path(path)).module()


def run_files(run: str | Path) -> tuple[Path, Path]:
    """(network, summary) of a run directory (``final/network.pt``, or ``final/agent.pt`` for a baseline run)
    or of a results entry (the same files and ``summary.json`` side by side, as ``results/DOMAIN/ARCH_seedN/``)."""
    run = Path(run)
    for folder in (run / "final", run):
        for name in ("network.pt", "agent.pt"):
            if (folder / name).exists():
                return folder / name, folder / "summary.json"
    return run / "final" / "network.pt", run / "final" / "summary.json"


def read_final(run: str | Path, summary: RunSummary | None = None):
    """The final network of a run (a :class:`Network`) or, for a baseline run, its agent (an ``Agent``)."""
    path, _ = run_files(run)
    if path.name == "agent.pt":
        from cskill.baseline.agent_file import read_agent

        return read_agent(path, run=str(run), summary=summary)
    return read_network(path, run=str(run), summary=summary)


def policy_from_run(path: str | Path):
    """A trained network as a plain policy for ``python -m envs.record --policy run:DIR`` (an entry point).

    ``path``: a run directory (its ``final/network.pt``), a results entry or a ``network.pt``. Returns
    ``(env_id, env_kwargs, policy)`` where ``policy(obs, first)`` maps one observation
    to the env's action, zeroing the context memory when ``first`` is True.
    """
    from cskill.domain import Domain
    from cskill.trust import trusted_domain

    p = Path(path)
    net = read_final(p) if p.is_dir() else read_network(p)
    domain = Domain(trusted_domain(net.domain, source=str(p)))
    player = net.players().player(domain, 1)  # one slot: an evolved network or a trained agent alike

    def policy(obs, first: bool):
        if first:
            player.reset(None)
        with torch.no_grad():
            return player.act(np.asarray(obs, dtype=np.float32)[None])[0]

    return domain.env_id, dict(domain.cfg.env_kwargs), policy
