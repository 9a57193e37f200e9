"""Trained baseline agents on disk: policy weights plus plain metadata, loadable with ``weights_only=True``.

An ``agent.pt`` holds the policy's ``state_dict`` (tensors), the algorithm config,
the domain config (plain values), the seed and the env steps trained. The policy is
rebuilt from the spaces and its kwargs; nothing in the file runs code when loaded
(SB3's own model zip is kept for resuming only, in ``checkpoint/``).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from cskill.checkpoint import write_atomic
from cskill.config import Algo, AlgoConfig, DomainConfig, available, plain, typed
from cskill.domain import Domain
from cskill.limits import agent_size_errors
from cskill.summary import RunSummary
from cskill.trust import closed_name, run_groups, trusted_domain, typed_from_file

FORMAT = "cskill-agent/1"
FILE = "agent.pt"


class AgentFileError(ValueError):
    """A file that is not a readable cskill agent; the message names it."""


@dataclass
class AgentSpec:
    """A trained agent as the rollout engine's :class:`~cskill.evaluation.engine.PlayerSpec`: one individual,
    a picklable recipe (its algo's settings and its weights) that travels to worker processes."""

    label: str
    algo: dict[str, Any]
    state_dict: dict[str, torch.Tensor]

    def __len__(self) -> int:
        return 1

    def part(self, pop: slice) -> AgentSpec:
        if range(2)[pop] != range(1):  # individuals 0:1, the only one
            raise ValueError(f"an agent plays as one individual; individuals {pop.start}:{pop.stop} asked")
        return self

    def player(self, domain: Domain, n_tasks: int, backend: str = "fused"):
        from cskill.baseline.agents import AgentPlayer, rebuild_policy

        algo = typed(AlgoConfig, self.algo)
        return AgentPlayer(domain, algo, rebuild_policy(domain, algo, self.state_dict), n_tasks)


@dataclass
class Agent:
    """A trained baseline agent of one run (a :class:`~cskill.network_file.TrainedPolicy`, as a
    :class:`~cskill.network_file.Network` is)."""

    kind = "baseline"

    run: str
    arch: str  # the algo's name (its group in a study)
    seed: int
    algo: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    domain: DomainConfig
    timesteps: int = 0
    summary: RunSummary | None = None
    ablation: str = ""  # as a Network's: the study's name for the protocol its run ablates

    @property
    def family(self) -> str:
        return f"{self.arch}@{self.ablation}" if self.ablation else self.arch

    @property
    def label(self) -> str:
        return f"{self.family}/seed{self.seed}"

    def spec(self) -> AgentSpec:
        return AgentSpec(self.label, self.algo, self.state_dict)

    def players(self) -> AgentSpec:
        """What the rollout engine plays: this agent, as one individual."""
        return self.spec()


def save_agent(path: Path, policy, algo: AlgoConfig, domain: DomainConfig, seed: int, timesteps: int) -> None:
    """Write an agent file atomically."""
    blob = {
        "format": FORMAT,
        "state_dict": {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()},
        "algo": plain(algo),
        "domain": plain(domain),
        "seed": int(seed),
        "timesteps": int(timesteps),
    }
    buf = io.BytesIO()
    torch.save(blob, buf)
    write_atomic(Path(path), buf.getvalue(), what="agent file")


def read_agent(path: Path, run: str | None = None, summary: RunSummary | None = None) -> Agent:
    """Read an agent file (never running code from it); :class:`AgentFileError` names a bad one."""
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise AgentFileError(f"{path} does not exist: is {path.parent.parent} a finished baseline run?") from None
    except Exception as err:
        raise AgentFileError(
            f"{path} is not a cskill agent file (it cannot be read safely: "
            f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})"
        ) from None
    try:
        if not isinstance(blob, dict) or blob.get("format") != FORMAT:
            raise KeyError("format")
        algo = typed_from_file(AlgoConfig, blob["algo"], str(path))
        agent = Agent(
            str(run if run is not None else path.parent.parent),
            algo.name,
            int(blob["seed"]),
            plain(algo),
            dict(blob["state_dict"]),
            typed_from_file(DomainConfig, blob["domain"], str(path)),
            int(blob.get("timesteps", 0)),
            summary,
        )
    except Exception as err:
        raise AgentFileError(f"{path} is not a readable cskill agent ({type(err).__name__}: {err})") from None
    try:  # names from the file pick installed things only (its group names its cache entries and folders)
        closed_name(agent.arch, run_groups(), "algo.name", str(path))
        closed_name(agent.domain.name, available("domain"), "domain.name", str(path))
    except ValueError as err:
        raise AgentFileError(str(err)) from None
    bad = [k for k, v in agent.state_dict.items() if not isinstance(v, torch.Tensor) or not torch.isfinite(v).all()]
    if bad:
        raise AgentFileError(f"{path}: non-finite weights in {bad[:3]}")
    from cskill.checks import algo_size_errors

    too_big = algo_size_errors(algo, "its algo") + agent_size_errors(
        list(algo.net_arch),
        1,
        1,
        int(algo.lstm_hidden_size) if algo.kind is Algo.recurrent_ppo else 0,
        "its algo.net_arch",
    )
    if too_big:  # before anything is built
        raise AgentFileError(f"{path}: {too_big[0]}")
    from cskill.baseline.agents import rebuild_policy

    try:  # its weights must be exactly its policy's (built from the installed domain's spaces)
        rebuild_policy(Domain(trusted_domain(agent.domain, source=str(path))), algo, agent.state_dict)
    except RuntimeError as err:
        first = str(err).strip().splitlines()
        raise AgentFileError(f"{path}: its weights do not fit its policy ({' '.join(first[:2])})") from None
    return agent
