"""``algo=rppo_arch`` (and ``algo=ppo_arch``): this package's Context, Skill and Controller, trained by PPO.

The actor is exactly an evolved network of the chosen architecture (:class:`~cskill.networks.ContextSkillNet`:
the Context LSTM cell of 10 on the observation, the Skill MLP 10-5, the Controller of 20 with tanh outputs),
and its weights convert to that architecture's genome (:func:`actor_genome`), which the evolved engine plays
to the same actions. What PPO adds around it:

- **The action distribution** is built on the controller's tanh outputs ``y`` (one per action unit), so that
  its most likely action is the one the evolved engine takes from ``y``:

  - ``Discrete(n)`` actions: logits ``k * y`` (mode: the largest output, as ``argmax``);
  - ``MultiBinary(n)`` actions (seen through ``Discrete(2**n)``, as every baseline sees them): the logit of
    the action whose bits are ``b`` is ``k * sum_i b_i y_i``, which makes the bits independent Bernoullis
    with logits ``k * y_i`` (mode: bit i fires when ``y_i > 0``, as ``threshold``);
  - ``Box(n)`` actions: a Gaussian whose mean is ``y`` (mode: ``y``, as ``tanh``), with SB3's learned
    state-independent log standard deviation.

  ``k = exp(log_scale)`` is one learned number (1 at the start); it sharpens the distribution and never changes
  its mode, so it is not part of the genome.
- **Memory**: the context is the policy's one-layer LSTM of 10 units (the same gates as ``nn.LSTMCell``),
  zeroed where every baseline's is, at each task's start (``TaskAsEpisode``), exactly where evolution zeroes
  it.
- **One algorithm and one critic** (``rppo_arch``): all three architectures are trained by sb3-contrib's
  RecurrentPPO, with the same rollouts, the same minibatches of whole sequences and the same settings. ``s``'s
  actor is memoryless inside it: its skill reads the observation only, and the actor LSTM's output is never
  read (its weights get no gradient and are not part of the genome). The critic is the same network for the
  three: its own LSTM of 10 units on the observation (sb3-contrib's ``enable_critic_lstm``, not shared with
  the actor), then an MLP (``algo.net_arch``, tanh) on ``[its h_t, obs_t]``. It never sees the actor's context,
  so the actor's architecture is the only difference between the three. It is used in training only.
- ``ppo_arch`` is the earlier arm, kept so that its runs can be read: ``cs`` and ``c`` by RecurrentPPO with a
  critic reading the actor's context ``h_t`` (``shared_lstm``), ``s`` by plain PPO with a critic on the
  observation alone. Its optimizer and critic differ with the architecture.

Weights start as torch's defaults (as a fresh :class:`~cskill.networks.ContextSkillNet`), not SB3's orthogonal
initialization.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from cskill.networks import CONTEXT_SIZE, ContextSkillNet, has_context, module_to_genome

__all__ = ["ArchPolicy", "ArchRecurrentPolicy", "actor_genome"]


def _action_units(action_space: gymnasium.Space, n_act: int | None) -> tuple[int, np.ndarray | None]:
    """(controller outputs, the (2**n, n) bit matrix of a Discrete(2**n) seen for MultiBinary(n), or None)."""
    if isinstance(action_space, gymnasium.spaces.Box):
        return int(action_space.shape[0]), None
    if not isinstance(action_space, gymnasium.spaces.Discrete):
        raise ValueError(f"ppo_arch plays Discrete or Box action spaces, got {action_space}")
    n = int(action_space.n)
    if n_act is None or n_act == n:
        return n, None
    if 2**n_act != n:
        raise ValueError(f"a Discrete({n}) action space cannot stand for {n_act} binary outputs")
    k = np.arange(n)
    return n_act, ((k[:, None] >> np.arange(n_act)) & 1).astype(np.float32)  # MultiBinaryAsDiscrete's order


class ActorCritic(nn.Module):
    """SB3's ``mlp_extractor``: the actor's Skill and Controller (taking ``[h_t, obs]`` or ``obs``) and the critic.

    ``forward_actor`` returns the controller's tanh outputs (``latent_dim_pi`` = action units).
    """

    def __init__(self, arch: str, n_obs: int, n_act: int, critic: list[int], critic_context: bool):
        super().__init__()
        net = ContextSkillNet(arch, n_obs, n_act)  # its modules, with their torch default initialization
        self.arch, self.n_obs = arch, n_obs
        self.context_in = has_context(arch)
        self.skill = net.skill if net.has_skill else None
        self.controller = net.controller
        # critic_context: the critic reads [h_t, obs_t] (an LSTM's h_t, its own or the actor's), else obs_t alone
        layers, width = [], (CONTEXT_SIZE if critic_context else 0) + n_obs
        for h in critic:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        self.critic = nn.Sequential(*layers)
        self.latent_dim_pi, self.latent_dim_vf = n_act, width

    def forward_actor(self, latent: torch.Tensor) -> torch.Tensor:
        parts = [latent[..., :CONTEXT_SIZE]] if self.context_in else []
        if self.skill is not None:
            parts.append(self.skill(latent[..., -self.n_obs :]))
        return self.controller(torch.cat(parts, -1) if len(parts) > 1 else parts[0])

    def forward_critic(self, latent: torch.Tensor) -> torch.Tensor:
        return self.critic(latent)

    def forward(self, latent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(latent), self.forward_critic(latent)


class ActionHead(nn.Module):
    """SB3's ``action_net``: controller outputs ``y`` -> the distribution's logits (``k y`` or ``k B y``) or mean."""

    def __init__(self, gaussian: bool, combos: np.ndarray | None):
        super().__init__()
        self.gaussian = gaussian
        if not gaussian:
            self.log_scale = nn.Parameter(torch.zeros(()))
        self.register_buffer("combos", None if combos is None else torch.as_tensor(combos), persistent=False)

    def forward(self, y: torch.Tensor) -> torch.Tensor:
        if self.gaussian:
            return y
        z = y if self.combos is None else y @ self.combos.T
        return z * self.log_scale.exp()


class _Arch:
    """What both policies share: the arch's extractor and the action head on its outputs."""

    def _setup(self, arch: str, n_act: int | None, critic, critic_context: bool) -> None:
        self.arch, self.critic_arch, self.critic_context = arch, list(critic), critic_context
        self.n_units, self.combos = _action_units(self.action_space, n_act)

    def _build_mlp_extractor(self) -> None:
        n_obs = int(np.prod(self.observation_space.shape))
        self.mlp_extractor = ActorCritic(self.arch, n_obs, self.n_units, self.critic_arch, self.critic_context)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = ActionHead(isinstance(self.action_space, gymnasium.spaces.Box), self.combos)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)


class ArchPolicy(_Arch, ActorCriticPolicy):
    """``ppo_arch``'s ``s`` (and ``s_large``): no memory, trained by plain PPO."""

    def __init__(self, observation_space, action_space, lr_schedule, arch: str, n_act=None, critic=(64, 64), **kw):
        if has_context(arch):
            raise ValueError(f"{arch!r} has a context module: use ArchRecurrentPolicy")
        self.observation_space, self.action_space = observation_space, action_space  # for _setup, before nn.Module
        self._setup(arch, n_act, critic, critic_context=False)
        super().__init__(observation_space, action_space, lr_schedule, ortho_init=False, **kw)


class ArchRecurrentPolicy(_Arch, RecurrentActorCriticPolicy):
    """The actor of any architecture in RecurrentPPO: the context is the policy's actor LSTM of 10, and the actor
    sees ``[h_t, obs_t]`` (``s``: ``obs_t`` alone).

    ``own_critic_lstm`` (``rppo_arch``): the critic has its own LSTM of 10 on the observation and reads
    ``[its h_t, obs_t]``, the same for every architecture. False (``ppo_arch``, ``cs`` and ``c`` only): the critic
    reads the actor's ``h_t`` (``shared_lstm``).
    """

    def __init__(
        self,
        observation_space,
        action_space,
        lr_schedule,
        arch: str,
        n_act=None,
        critic=(64, 64),
        own_critic_lstm: bool = False,
        **kw,
    ):
        if not own_critic_lstm and not has_context(arch):
            raise ValueError(f"{arch!r} has no context module to share with a critic: use own_critic_lstm")
        self.observation_space, self.action_space = observation_space, action_space
        self._setup(arch, n_act, critic, critic_context=True)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            ortho_init=False,
            lstm_hidden_size=CONTEXT_SIZE,
            n_lstm_layers=1,
            shared_lstm=not own_critic_lstm,
            enable_critic_lstm=own_critic_lstm,
            **kw,
        )

    @staticmethod
    def _process_sequence(features, lstm_states, episode_starts, lstm):
        """sb3-contrib's LSTM pass (the actor's or the critic's), its output joined by the observation:
        ``[h_t, obs_t]``."""
        out, states = RecurrentActorCriticPolicy._process_sequence(features, lstm_states, episode_starts, lstm)
        return torch.cat([out, features], -1), states


def actor_genome(policy, arch: str) -> np.ndarray:
    """The actor's weights as the genome of ``arch`` (the layout of :func:`cskill.networks.layout`), float32."""
    ext = policy.mlp_extractor
    net = ContextSkillNet(arch, ext.n_obs, ext.latent_dim_pi)
    with torch.no_grad():
        if net.has_context:
            lstm = policy.lstm_actor
            for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
                getattr(net.context, name).copy_(getattr(lstm, f"{name}_l0"))
        if net.has_skill:
            net.skill.load_state_dict(ext.skill.state_dict())
        net.controller.load_state_dict(ext.controller.state_dict())
    return module_to_genome(net).numpy()
