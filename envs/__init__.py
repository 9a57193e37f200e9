"""Gymnasium environments of cskill: Flappy Ball (pymunk), LunarLander (Box2D), Driving (highway-env).

Importing this package registers the ids with Gymnasium::

    import gymnasium, envs
    env = gymnasium.make("cskill/FlappyBall-v0")
    vec = gymnasium.make_vec("cskill/FlappyBall-v0", num_envs=8, vectorization_mode="vector_entry_point")
"""

from gymnasium.envs.registration import register, registry

if "cskill/FlappyBall-v0" not in registry:
    register(
        id="cskill/FlappyBall-v0",
        entry_point="envs.flappy_ball.env:FlappyBallEnv",
        vector_entry_point="envs.flappy_ball.env:FlappyBallVectorEnv",
        max_episode_steps=500,
    )
if "cskill/LunarLander-v0" not in registry:
    register(
        id="cskill/LunarLander-v0",
        entry_point="envs.lunar_lander.env:LunarLanderEnv",
        vector_entry_point="envs.lunar_lander.vector:LunarLanderVectorEnv",
        max_episode_steps=1000,
    )
    register(
        id="cskill/LunarLanderContinuous-v0",
        entry_point="envs.lunar_lander.env:LunarLanderEnv",
        vector_entry_point="envs.lunar_lander.vector:LunarLanderVectorEnv",
        max_episode_steps=1000,
        kwargs={"continuous": True},
    )
if "cskill/Driving-v0" not in registry:
    register(
        id="cskill/Driving-v0",
        entry_point="envs.driving.env:DrivingEnv",
        vector_entry_point="envs.driving.env:DrivingVectorEnv",
        max_episode_steps=600,
    )
