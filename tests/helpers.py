"""Test helpers built on public APIs only."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.vector import SyncVectorEnv

import envs  # noqa: F401
from envs.wrappers import PerturbParameters


def sync_vector(env_id: str, n: int, params: dict[str, np.ndarray] | None = None) -> SyncVectorEnv:
    """A SyncVectorEnv of single envs whose first episode has sub-env i's ``params`` and later ones nominal.

    That is what the batched envs do with per-sub-env params at ``reset`` and NEXT_STEP autoreset.
    """
    def make(i: int):
        def thunk():
            env = gymnasium.make(env_id)
            if params:
                first = {k: float(v[i]) for k, v in params.items()}
                env = PerturbParameters(env, schedule=[first] + [{}] * 1000)
            return env
        return thunk
    return SyncVectorEnv([make(i) for i in range(n)])
