"""Gradient-RL baselines (stable-baselines3 PPO with a frame stack, sb3-contrib RecurrentPPO) on the same
domains, training ranges and study episodes as the evolved networks; ``python baseline.py +domain=fb``."""
