"""The baselines' training envs, all in the domain's batched env: one SB3 ``VecEnv`` with no loop over envs.

:class:`BatchedTrainingEnv` plays ``n`` training envs of :func:`~cskill.baseline.agents.make_env` in the
domain's vector env (its ``vector_entry_point``, autoreset disabled), and returns what
``DummyVecEnv([Monitor(make_env(domain, seed, i, start)) for i in range(n)])`` returns, step for step:

- each env's parameter draws come from its own generator and task sampler, exactly as ``PerturbParameters``
  draws them; its courses from its own sub-env's generator, seeded by ``seed(s)`` (``s + i``) at the first reset;
- a task is one episode to the agent (``TaskAsEpisode``): an inner episode's end resets the sub-env at once,
  and only the task's last one ends the agent's episode, with ``info["inner_episodes"]`` (each inner episode's
  ``return``, ``length`` and ``final_info``) and Monitor's ``info["episode"]`` (``r``, ``l``, ``t``);
- ``MultiBinary`` envs take ``Discrete(2**n)`` actions (``MultiBinaryAsDiscrete``'s bit order);
- the SB3 conventions of ``DummyVecEnv``: float32 rewards, ``info["terminal_observation"]`` and
  ``info["TimeLimit.truncated"]`` at an agent episode's end, the env reset in the same step.

A step's info holds what SB3 and the baselines read: ``TimeLimit.truncated`` on every step, the rest at an
agent episode's end. An inner episode's ``final_info`` is the batched env's info row for that sub-env: its keys
are the batched env's (they differ a little from the single env's), and it holds every objective's and
metric's source. The tests bind it to the ``DummyVecEnv`` stack: the same observations, rewards, ends and
episode records on every domain, and the same RecurrentPPO weights on FB.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from cskill.domain import Domain
from envs.wrappers import Sampler

__all__ = ["BatchedTrainingEnv"]


def _row(info: dict[str, Any], i: int, n: int) -> dict[str, Any]:
    """Sub-env i's entries of a vector env's info (arrays or lists of length n, dicts of them); no "_key" masks."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        if k.startswith("_"):
            continue
        if isinstance(v, dict):
            out[k] = _row(v, i, n)
        elif isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n:
            out[k] = v[i].item() if v.ndim == 1 else v[i].copy()
        elif isinstance(v, (list, tuple)) and len(v) == n:
            out[k] = v[i]
    return out


class BatchedTrainingEnv(VecEnv):
    """Training envs in the domain's batched env, one per entry of ``draws`` (see the module's docstring).

    Args:
        domain: the domain (its env id and env settings).
        draws: each env's parameter draws, (generator, sampler) as ``make_env`` gives them to
            ``PerturbParameters``.
        episodes: inner episodes per agent episode (``TaskAsEpisode``'s).
    """

    def __init__(self, domain: Domain, draws: Sequence[tuple[np.random.Generator, Sampler]], episodes: int):
        from cskill.evaluation.engine import make_vector_env

        n_envs = len(draws)
        self.venv = make_vector_env(domain, n_envs)
        self._rngs = [rng for rng, _ in draws]
        self._samplers = [sampler for _, sampler in draws]
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        self.episodes = episodes
        obs_space, act_space = self.venv.single_observation_space, self.venv.single_action_space
        self.n_bits = 0
        if isinstance(act_space, gymnasium.spaces.MultiBinary):
            self.n_bits = int(act_space.n)
            act_space = gymnasium.spaces.Discrete(2**self.n_bits)
        super().__init__(n_envs, obs_space, act_space)
        n = n_envs
        self._ret = np.zeros(n)  # the inner episode's return and length
        self._len = np.zeros(n, dtype=np.int64)
        self._task_ret = np.zeros(n)  # the agent episode's (Monitor's)
        self._task_len = np.zeros(n, dtype=np.int64)
        self._done: list[list[dict[str, Any]]] = [[] for _ in range(n)]
        self._t_start = time.time()
        self._obs: np.ndarray | None = None
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ resets
    def _reset_slot(self, i: int, seed: int | None) -> None:
        """Sub-env i starts a new episode: its next parameter draw, its seed (None: its generator goes on)."""
        seeds: list[int | None] = [None] * self.num_envs
        seeds[i] = seed
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[i] = True
        params = self._samplers[i](self._rngs[i])
        self._obs, _ = self.venv.reset(seed=seeds, options={"params": params, "reset_mask": mask})
        self._ret[i], self._len[i] = 0.0, 0

    def reset(self):
        for i in range(self.num_envs):
            if self._options[i]:
                raise ValueError("the batched training env takes no reset options")
            self._reset_slot(i, self._seeds[i])
            self._done[i] = []
            self._task_ret[i], self._task_len[i] = 0.0, 0
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs.astype(np.float32, copy=True)

    # ------------------------------------------------------------------ steps
    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        from envs.wrappers import bits

        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        actions = bits(self._actions, self.n_bits) if self.n_bits else self._actions
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        reward = np.asarray(reward, dtype=np.float64)
        self._ret += reward
        self._len += 1
        self._task_ret += reward
        self._task_len += 1
        ended = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        self._obs = obs
        final_obs = obs.astype(np.float32, copy=True)
        for i in np.flatnonzero(ended).tolist():  # the few sub-envs whose episode just ended
            final = _row(info, i, self.num_envs)
            self._done[i].append({"return": float(self._ret[i]), "length": int(self._len[i]), "final_info": final})
            if len(self._done[i]) >= self.episodes:
                term, trunc = bool(terminated[i]), bool(truncated[i])
                episode = {
                    "r": round(float(self._task_ret[i]), 6),
                    "l": int(self._task_len[i]),
                    "t": round(time.time() - self._t_start, 6),
                }
                infos[i] = {
                    **final,
                    "inner_episodes": self._done[i],
                    "episode": episode,
                    "TimeLimit.truncated": trunc and not term,
                    "terminal_observation": final_obs[i],
                }
                dones[i] = True
                self._done[i] = []
                self._task_ret[i], self._task_len[i] = 0.0, 0
            self._reset_slot(i, None)  # the next episode of the task, or the next task's first
        return self._obs.astype(np.float32, copy=True), reward.astype(np.float32), dones, infos

    # ------------------------------------------------------------------ the rest of SB3's VecEnv
    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * len(self._get_indices(indices))
        raise AttributeError(f"the batched training env has no per-env attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"the batched training env's envs have no settable attributes (got {attr_name!r})")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        raise AttributeError(f"the batched training env's envs have no methods to call (got {method_name!r})")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        from stable_baselines3.common.monitor import Monitor

        from envs.wrappers import MultiBinaryAsDiscrete, PerturbParameters, TaskAsEpisode

        played: Sequence[type] = (Monitor, TaskAsEpisode, PerturbParameters) + (
            (MultiBinaryAsDiscrete,) if self.n_bits else ()
        )
        return [any(issubclass(w, wrapper_class) for w in played)] * len(self._get_indices(indices))
