"""The paper's CARLA driving domain on highway-env: tracks as data (``track``), the car (``physics``), the envs."""

from envs.driving.env import DrivingEnv, DrivingVectorEnv
from envs.driving.physics import PARAMETERS

__all__ = ["DrivingEnv", "DrivingVectorEnv", "PARAMETERS"]
