"""The baseline agents: stable-baselines3 PPO (frame stack) and sb3-contrib RecurrentPPO, on the domain's env.

Training envs are the domain's single Gymnasium env seen as the agent sees it:
``PerturbParameters`` with :func:`~envs.wrappers.task_sampler` (one parameter per
task in its training range, a fresh value per episode, as evolution), then
``TaskAsEpisode`` (a task's episodes played as one, so an LSTM's state lasts the task
exactly like the context module's; one episode when the domain resets memory per
episode), then ``MultiBinaryAsDiscrete`` for MultiBinary envs (RecurrentPPO cannot
take MultiBinary actions). The reward is the env's own.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from cskill import streams
from cskill.config import Algo, AlgoConfig, MemoryReset
from cskill.domain import ActionMap, Domain
from cskill.networks import has_context
from envs.wrappers import MultiBinaryAsDiscrete, PerturbParameters, TaskAsEpisode, bits, task_sampler


def episodes_per_outer(domain: Domain) -> int:
    """Inner episodes per agent-visible episode: a task's (memory kept across them) or 1."""
    return 1 if domain.cfg.memory_reset is MemoryReset.episode else domain.cfg.episodes_per_task


def _draws(domain: Domain, seed: int | None, index: int, start: int):
    """Training env ``index``'s parameter draws: (its generator, its task sampler), as ``PerturbParameters``
    takes them (the generator from the OS's entropy when ``seed`` is None)."""
    ss = None if seed is None else np.random.SeedSequence(streams.baseline_env(seed, index, start))
    ranges = {name: tuple(p.train) for name, p in domain.cfg.parameters.items()}
    return np.random.default_rng(ss), task_sampler(ranges, domain.cfg.episodes_per_task)


def make_env(domain: Domain, seed: int | None = None, index: int = 0, start: int = 0) -> gymnasium.Env:
    """One training env: training-range parameters per task and episode, a task as one episode."""
    env = domain.make_env()
    rng, sampler = _draws(domain, seed, index, start)
    env = PerturbParameters(env, sampler=sampler, seed=rng)  # default_rng(rng) is rng itself
    env = TaskAsEpisode(env, episodes_per_outer(domain))
    if isinstance(env.action_space, gymnasium.spaces.MultiBinary):
        env = MultiBinaryAsDiscrete(env)
    return env


def make_vec_env(domain: Domain, algo: AlgoConfig, n_envs: int, seed: int, start: int = 0, batched: bool = True):
    """The SB3 vector env of training (``start``: the env step it resumes from, so a resumed run draws anew).

    ``batched``: the envs in the domain's batched env (:class:`~cskill.baseline.vec_env.BatchedTrainingEnv`, no
    loop over envs in a step); False: ``DummyVecEnv`` over :func:`make_env`'s single envs, which it reproduces
    step for step (its reference in the tests and the benchmark).
    """
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

    if batched:
        from cskill.baseline.vec_env import BatchedTrainingEnv

        venv = BatchedTrainingEnv(
            domain, [_draws(domain, seed, i, start) for i in range(n_envs)], episodes_per_outer(domain)
        )
    else:
        venv = DummyVecEnv([lambda i=i: Monitor(make_env(domain, seed, i, start)) for i in range(n_envs)])
    venv.seed(streams.int_seed(streams.baseline_vec_env(seed, start)))
    venv = VecFrameStack(venv, algo.n_stack) if algo.n_stack > 1 else venv
    if algo.normalize_reward:  # rewards only: the policy sees the env's own observations, in training and tests
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=algo.gamma)
    return venv


def reward_scale(venv) -> dict | None:
    """VecNormalize's running return statistics (plain numbers, for the checkpoint), or None."""
    rms = getattr(venv, "ret_rms", None)
    return None if rms is None else {"mean": float(rms.mean), "var": float(rms.var), "count": float(rms.count)}


def set_reward_scale(venv, stats: dict | None) -> None:
    """Restore what :func:`reward_scale` saved."""
    if stats is not None and hasattr(venv, "ret_rms"):
        venv.ret_rms.mean, venv.ret_rms.var, venv.ret_rms.count = stats["mean"], stats["var"], stats["count"]


def spaces_of(domain: Domain, algo: AlgoConfig) -> tuple[gymnasium.Space, gymnasium.Space]:
    """(observation, action) spaces the agent sees, exactly as in training (stacked, discretized), from the
    domain's own spaces without building an env: a ``MultiBinary`` action space becomes ``Discrete(2**n)``
    (:class:`~envs.wrappers.MultiBinaryAsDiscrete`), a frame stack stacks the observation space as SB3's
    ``VecFrameStack`` does (a test binds the two to the training env's)."""
    from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

    obs, act = domain.observation_space, domain.action_space
    if isinstance(act, gymnasium.spaces.MultiBinary):
        act = gymnasium.spaces.Discrete(2 ** int(act.n))
    if algo.n_stack > 1:
        obs = StackedObservations(1, algo.n_stack, obs).stacked_observation_space
    return obs, act


def is_recurrent(algo: AlgoConfig) -> bool:
    """True when the agent is trained by RecurrentPPO: recurrent_ppo, rppo_arch, and ppo_arch with a context."""
    if algo.kind in (Algo.recurrent_ppo, Algo.rppo_arch):
        return True
    return algo.kind is Algo.ppo_arch and has_context(algo.arch)


def policy_kwargs(algo: AlgoConfig, domain: Domain) -> dict[str, Any]:
    """The policy's constructor arguments (plain values, from the algo and the domain's action units)."""
    if algo.kind in (Algo.ppo_arch, Algo.rppo_arch):
        kw: dict[str, Any] = {"arch": algo.arch, "n_act": int(domain.n_act), "critic": list(algo.net_arch)}
        return {**kw, "own_critic_lstm": True} if algo.kind is Algo.rppo_arch else kw
    out: dict[str, Any] = {"net_arch": list(algo.net_arch)}
    if algo.kind is Algo.recurrent_ppo:
        out.update(lstm_hidden_size=int(algo.lstm_hidden_size), enable_critic_lstm=bool(algo.enable_critic_lstm))
    return out


def policy_class(algo: AlgoConfig):
    """The SB3 policy class of an algorithm."""
    if algo.kind in (Algo.ppo_arch, Algo.rppo_arch):
        from cskill.baseline.arch_policy import ArchPolicy, ArchRecurrentPolicy

        return ArchRecurrentPolicy if is_recurrent(algo) else ArchPolicy
    if algo.kind is Algo.recurrent_ppo:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

        return RecurrentActorCriticPolicy
    from stable_baselines3.common.policies import ActorCriticPolicy

    return ActorCriticPolicy


def algorithm(algo: AlgoConfig):
    """The SB3 algorithm class (RecurrentPPO for an agent with an LSTM, else PPO)."""
    if is_recurrent(algo):
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    from stable_baselines3 import PPO

    return PPO


def new_model(domain: Domain, algo: AlgoConfig, venv, seed: int, tb_dir: str | None = None):
    """A fresh SB3 model of ``algo`` on ``venv`` (CPU, seeded)."""
    cls = algorithm(algo)
    return cls(
        policy_class(algo),
        venv,
        learning_rate=algo.learning_rate,
        n_steps=algo.n_steps,
        batch_size=algo.batch_size,
        n_epochs=algo.n_epochs,
        gamma=algo.gamma,
        gae_lambda=algo.gae_lambda,
        ent_coef=algo.ent_coef,
        clip_range=algo.clip_range,
        policy_kwargs=policy_kwargs(algo, domain),
        seed=seed,
        device="cpu",
        verbose=0,
    )


def rebuild_policy(domain: Domain, algo: AlgoConfig, state_dict: dict):
    """The trained policy from its weights alone (no pickled code): built from the spaces and kwargs."""
    obs_space, act_space = spaces_of(domain, algo)
    policy = policy_class(algo)(obs_space, act_space, lambda _: 0.0, **policy_kwargs(algo, domain))
    policy.load_state_dict(state_dict)
    policy.set_training_mode(False)
    return policy


class AgentPlayer:
    """A trained policy playing many slots at once (deterministic actions), memory reset on request.

    The frame stack is SB3's ``VecFrameStack`` layout (the newest observation last,
    zeros before the first); the LSTM state is RecurrentPPO's, zeroed through
    ``episode_start``. MultiBinary envs get the bits of the Discrete action back.
    """

    def __init__(self, domain: Domain, algo: AlgoConfig, policy, slots: int):
        self.domain, self.algo, self.policy, self.slots = domain, algo, policy, slots
        self.recurrent = is_recurrent(algo)
        self.n_obs = domain.n_obs
        self.stack = np.zeros((slots, algo.n_stack * self.n_obs), dtype=np.float32)
        self.state = None
        self.starts = np.ones(slots, dtype=bool)
        self.n_bits = domain.n_act if domain.action is ActionMap.threshold else 0  # MultiBinary(n_act) envs

    def reset(self, mask: np.ndarray | None) -> None:
        mask = np.ones(self.slots, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.stack[mask] = 0.0
        self.starts = self.starts | mask

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if self.recurrent:
            action, self.state = self.policy.predict(
                obs, state=self.state, episode_start=self.starts, deterministic=True
            )
        else:
            self.stack = np.roll(self.stack, -self.n_obs, axis=1)
            self.stack[:, -self.n_obs :] = obs
            action, _ = self.policy.predict(self.stack, deterministic=True)
        self.starts = np.zeros(self.slots, dtype=bool)
        if isinstance(self.policy.action_space, gymnasium.spaces.Box) and np.isnan(action).any():
            raise FloatingPointError(f"the {self.algo.name} agent output NaN; check the agent file")
        return bits(action, self.n_bits) if self.n_bits else action
