"""Skill, Context and Controller modules, their genome layout, and the batched population form.

Architectures (n observations, a action outputs; docs/protocol.md):

- ``cs``: controller on concat[context h_t (10), skill output (5)]
- ``c``: controller on h_t
- ``s``: controller on the skill output
- ``s_large``: ``s`` with a wider skill hidden layer, about as many parameters as ``cs``

Genome layout: the order of ``ContextSkillNet(...).named_parameters()``, i.e.
``context.weight_ih, context.weight_hh, context.bias_ih, context.bias_hh`` (LSTM
gates in torch's i, f, g, o order), ``skill.0.weight, skill.0.bias, skill.2.weight,
skill.2.bias``, ``controller.0.weight, controller.0.bias, controller.2.weight,
controller.2.bias``, each flattened row-major; modules an architecture lacks are
absent. :func:`layout` lists it; :func:`genome_to_module` and
:func:`module_to_genome` convert both ways.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from cskill.config import Arch

CONTEXT_SIZE = 10
SKILL_HIDDEN = 10
SKILL_OUT = 5
CONTROLLER_HIDDEN = 20
ARCHS = tuple(a.value for a in Arch)  # the one list of architectures (cskill.config.Arch), in report order


def has_context(arch: str) -> bool:
    """True for the architectures with a context module (``cs``, ``c``)."""
    return arch in ("cs", "c")


def _skill_hidden(arch: str, n_obs: int, n_act: int) -> int:
    if arch != "s_large":
        return SKILL_HIDDEN
    target = count_params("cs", n_obs, n_act)
    controller = SKILL_OUT * CONTROLLER_HIDDEN + CONTROLLER_HIDDEN + CONTROLLER_HIDDEN * n_act + n_act
    # skill params = n*H + H + 5H + 5; pick H closest to the CS count
    return max(1, round((target - controller - SKILL_OUT) / (n_obs + 1 + SKILL_OUT)))


class ContextSkillNet(nn.Module):
    """One network of any architecture; acts in a plain Gymnasium loop via :meth:`act`.

    Example:
        >>> net = ContextSkillNet("cs", n_obs=6, n_act=2)
        >>> sum(p.numel() for p in net.parameters())
        1207
    """

    def __init__(self, arch: str, n_obs: int, n_act: int):
        super().__init__()
        if arch not in ARCHS:
            raise ValueError(f"unknown architecture {arch!r}; choose one of {ARCHS}")
        self.arch, self.n_obs, self.n_act = arch, n_obs, n_act
        self.has_context = has_context(arch)
        self.has_skill = arch != "c"
        k = (CONTEXT_SIZE if self.has_context else 0) + (SKILL_OUT if self.has_skill else 0)
        if self.has_context:
            self.context = nn.LSTMCell(n_obs, CONTEXT_SIZE)
        if self.has_skill:
            h = _skill_hidden(arch, n_obs, n_act)
            self.skill = nn.Sequential(nn.Linear(n_obs, h), nn.Tanh(), nn.Linear(h, SKILL_OUT), nn.Tanh())
        self.controller = nn.Sequential(
            nn.Linear(k, CONTROLLER_HIDDEN), nn.Tanh(), nn.Linear(CONTROLLER_HIDDEN, n_act), nn.Tanh()
        )
        self.reset_memory()

    def reset_memory(self, batch: int = 1) -> None:
        """Zero the context memory (h, c): call at the first step of every task."""
        self.state = (torch.zeros(batch, CONTEXT_SIZE), torch.zeros(batch, CONTEXT_SIZE))

    def forward(self, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        """One step: returns the controller output and each module's output."""
        parts, out = [], {}
        if self.has_context:
            self.state = self.context(obs, self.state)
            out["context"] = self.state[0]
            parts.append(self.state[0])
        if self.has_skill:
            out["skill"] = self.skill(obs)
            parts.append(out["skill"])
        out["action"] = self.controller(torch.cat(parts, -1))
        return out

    @torch.no_grad()
    def act(self, obs) -> torch.Tensor:
        """Controller output (tanh, in [-1, 1]) for one observation."""
        x = torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1)
        return self.forward(x)["action"][0]


@dataclass(frozen=True)
class Slot:
    """One parameter tensor of the genome: name, shape, offset into the genome."""

    name: str
    shape: tuple[int, ...]
    offset: int

    @property
    def size(self) -> int:
        return int(torch.Size(self.shape).numel())


def layout(arch: str, n_obs: int, n_act: int) -> list[Slot]:
    """The documented genome order for an architecture."""
    net = ContextSkillNet(arch, n_obs, n_act)
    slots, offset = [], 0
    for name, p in net.named_parameters():
        slots.append(Slot(name, tuple(p.shape), offset))
        offset += p.numel()
    return slots


def count_params(arch: str, n_obs: int, n_act: int) -> int:
    """Genome length of an architecture."""
    return sum(p.numel() for p in ContextSkillNet(arch, n_obs, n_act).parameters())


def genome_to_module(genome, arch: str, n_obs: int, n_act: int) -> ContextSkillNet:
    """A plain ``nn.Module`` holding one genome's weights."""
    net = ContextSkillNet(arch, n_obs, n_act)
    vec = torch.as_tensor(genome, dtype=torch.float32).reshape(-1)
    n = sum(p.numel() for p in net.parameters())
    if vec.numel() != n:
        raise ValueError(f"genome has {vec.numel()} genes, architecture {arch!r} needs {n}")
    nn.utils.vector_to_parameters(vec, net.parameters())
    return net


def module_to_genome(net: ContextSkillNet) -> torch.Tensor:
    """The genome (float32 vector) of a module."""
    return nn.utils.parameters_to_vector(net.parameters()).detach().clone()


class PopulationNet:
    """A whole population in few batched calls per time step (weights with a population axis).

    ``genomes``: (P, n_params). ``step(obs)`` takes (P, B, n_obs) and returns a dict of
    (P, B, ·) tensors; ``reset(mask)`` zeroes the memory where mask (P, B) is True.
    The weights are rearranged once: the LSTM's input and hidden weights and the
    skill's first layer form one matrix on ``[obs, h]`` (one ``baddbmm`` instead of
    three; the skill's block on ``h`` is zero), the four gates take one sigmoid.
    Equal to :class:`ContextSkillNet` to float32 rounding (tested: 1e-5).
    """

    def __init__(self, genomes: torch.Tensor, arch: str, n_obs: int, n_act: int):
        genomes = torch.as_tensor(genomes, dtype=torch.float32)
        self.arch, self.P = arch, genomes.shape[0]
        slots = layout(arch, n_obs, n_act)
        if genomes.shape[1] != sum(s.size for s in slots):
            raise ValueError(f"genomes have {genomes.shape[1]} genes, {arch!r} needs {sum(s.size for s in slots)}")
        w = {s.name: genomes[:, s.offset : s.offset + s.size].reshape(self.P, *s.shape) for s in slots}
        self.has_context = arch in ("cs", "c")
        self.has_skill = arch != "c"
        self.h = self.c = None
        self._first(w, n_obs)
        t = lambda m: m.transpose(1, 2).contiguous()  # noqa: E731
        if self.has_skill:
            self.w_s2, self.b_s2 = t(w["skill.2.weight"]), w["skill.2.bias"].unsqueeze(1)
        self.w_c0, self.b_c0 = t(w["controller.0.weight"]), w["controller.0.bias"].unsqueeze(1)
        self.w_c2, self.b_c2 = t(w["controller.2.weight"]), w["controller.2.bias"].unsqueeze(1)

    def _first(self, w: dict, n_obs: int) -> None:
        """One (P, n_obs [+ h], gates [+ skill hidden]) matrix for everything that reads the observation."""
        blocks, biases = [], []
        if self.has_context:
            blocks.append(torch.cat([w["context.weight_ih"], w["context.weight_hh"]], 2))
            biases.append(w["context.bias_ih"] + w["context.bias_hh"])
        if self.has_skill:
            ws = w["skill.0.weight"]
            if self.has_context:
                ws = torch.cat([ws, torch.zeros(self.P, ws.shape[1], CONTEXT_SIZE)], 2)
            blocks.append(ws)
            biases.append(w["skill.0.bias"])
        self.w_in = torch.cat(blocks, 1).transpose(1, 2).contiguous()
        self.b_in = torch.cat(biases, 1).unsqueeze(1)

    def reset(self, mask: torch.Tensor | None, batch: int) -> None:
        """Zero (h, c) where mask is True (all of it when mask is None)."""
        if self.h is None or mask is None:
            self.h = torch.zeros(self.P, batch, CONTEXT_SIZE)
            self.c = torch.zeros(self.P, batch, CONTEXT_SIZE)
            return
        keep = (~mask).unsqueeze(-1).float()
        self.h = self.h * keep
        self.c = self.c * keep

    def step(self, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        """One time step for everyone."""
        out, g4 = {}, 4 * CONTEXT_SIZE
        x = torch.cat([obs, self.h], -1) if self.has_context else obs
        pre = torch.baddbmm(self.b_in, x, self.w_in)
        parts = []
        if self.has_context:
            sig = torch.sigmoid(pre[..., :g4])  # i, f, (g), o
            k = CONTEXT_SIZE
            self.c = sig[..., k : 2 * k] * self.c + sig[..., :k] * torch.tanh(pre[..., 2 * k : 3 * k])
            self.h = sig[..., 3 * k : g4] * torch.tanh(self.c)
            out["context"] = self.h
            parts.append(self.h)
        if self.has_skill:
            hid = torch.tanh(pre[..., g4:] if self.has_context else pre)
            out["skill"] = torch.tanh(torch.baddbmm(self.b_s2, hid, self.w_s2))
            parts.append(out["skill"])
        x = torch.cat(parts, -1) if len(parts) > 1 else parts[0]
        hid = torch.tanh(torch.baddbmm(self.b_c0, x, self.w_c0))
        out["action"] = torch.tanh(torch.baddbmm(self.b_c2, hid, self.w_c2))
        return out
