"""Gymnasium environments of cskill: Flappy Ball (pymunk), LunarLander (Box2D), Driving (highway-env),
CartPole and Pendulum (Gymnasium's, with their physics set per episode).

Importing this package registers the ids with Gymnasium::

    import gymnasium, envs
    env = gymnasium.make("cskill/FlappyBall-v0")
    vec = gymnasium.make_vec("cskill/FlappyBall-v0", num_envs=8, vectorization_mode="vector_entry_point")

Each id's single env comes wrapped in :class:`envs.checker.ResetSafeEnvChecker` (Gymnasium's
passive checker, safe for a refused first reset) in place of Gymnasium's own.
"""

from gymnasium.envs.registration import register, registry

if "cskill/FlappyBall-v0" not in registry:
    register(
        id="cskill/FlappyBall-v0",
        entry_point="envs.checker:flappy_ball",
        vector_entry_point="envs.flappy_ball.env:FlappyBallVectorEnv",
        max_episode_steps=500,
        disable_env_checker=True,  # ours instead (envs/checker.py)
    )
if "cskill/LunarLander-v0" not in registry:
    register(
        id="cskill/LunarLander-v0",
        entry_point="envs.checker:lunar_lander",
        vector_entry_point="envs.lunar_lander.vector:LunarLanderVectorEnv",
        max_episode_steps=1000,
        disable_env_checker=True,
    )
    register(
        id="cskill/LunarLanderContinuous-v0",
        entry_point="envs.checker:lunar_lander",
        vector_entry_point="envs.lunar_lander.vector:LunarLanderVectorEnv",
        max_episode_steps=1000,
        disable_env_checker=True,
        kwargs={"continuous": True},
    )
if "cskill/Driving-v0" not in registry:
    register(
        id="cskill/Driving-v0",
        entry_point="envs.checker:driving",
        vector_entry_point="envs.driving.env:DrivingVectorEnv",
        max_episode_steps=600,
        disable_env_checker=True,
    )
if "cskill/CartPole-v0" not in registry:
    register(
        id="cskill/CartPole-v0",
        entry_point="envs.classic:cartpole",
        vector_entry_point="envs.classic:CartPoleVectorEnv",
        max_episode_steps=500,
        disable_env_checker=True,
    )
    register(
        id="cskill/Pendulum-v0",
        entry_point="envs.classic:pendulum",
        vector_entry_point="envs.classic:PendulumVectorEnv",
        max_episode_steps=200,
        disable_env_checker=True,
    )
