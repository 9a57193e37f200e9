"""LunarLander with per-instance engine powers and mass: the single env (``env``) and the batched form (``vector``)."""

from envs.lunar_lander.env import PARAMETERS, LunarLanderEnv
from envs.lunar_lander.vector import LunarLanderVectorEnv

__all__ = ["LunarLanderEnv", "LunarLanderVectorEnv", "PARAMETERS"]
