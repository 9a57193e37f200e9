"""Flappy Ball on pymunk: the batched simulator (``sim``), the Gymnasium envs (``env``), drawing (``render``)."""

from envs.flappy_ball.env import FlappyBallEnv, FlappyBallVectorEnv
from envs.flappy_ball.sim import PARAMETERS, FlappyBallSim, draw_course

__all__ = ["FlappyBallEnv", "FlappyBallVectorEnv", "FlappyBallSim", "PARAMETERS", "draw_course"]
