"""Environment benchmark: batched Flappy Ball vs single envs stepped in a Python loop."""

from __future__ import annotations

import time

import gymnasium
import numpy as np

import envs  # noqa: F401

FB = "cskill/FlappyBall-v0"


def _rate(fn, n_items: int) -> float:
    start = time.perf_counter()
    fn()
    return n_items / (time.perf_counter() - start)


def bench_flappy_ball(n: int = 768, steps: int = 500, loop_steps: int = 50) -> dict[str, float]:
    """Ball-steps per second of the vector env and of n single envs in a loop."""
    vec = gymnasium.make_vec(FB, num_envs=n, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 2, (steps, n, 2)).astype(np.int8)

    def run_vec():
        for t in range(steps):
            vec.step(acts[t])

    singles = [gymnasium.make(FB) for _ in range(n)]
    for i, e in enumerate(singles):
        e.reset(seed=i)

    def run_loop():
        for t in range(loop_steps):
            for i, e in enumerate(singles):
                e.step(acts[t, i])

    fast = _rate(run_vec, n * steps)
    slow = _rate(run_loop, n * loop_steps)
    return {"balls": n, "vector_ball_steps_per_s": fast, "loop_ball_steps_per_s": slow, "ratio": fast / slow}


def main() -> None:
    r = bench_flappy_ball()
    print(f"Flappy Ball, {r['balls']} balls, random actions, one core:")
    print(f"  vector env (vector_entry_point): {r['vector_ball_steps_per_s']:>12,.0f} ball-steps/s")
    print(f"  {r['balls']} single envs in a loop:    {r['loop_ball_steps_per_s']:>12,.0f} ball-steps/s")
    print(f"  ratio: {r['ratio']:.1f}x (target >= 20x; vector target >= 1,000,000/s)")
    r = bench_lunar_lander()
    print(f"LunarLander, {r['landers']} landers, random actions, one core:")
    print(f"  vector env (vector_entry_point): {r['vector_lander_steps_per_s']:>12,.0f} lander-steps/s")
    print(f"  SyncVectorEnv of single envs:    {r['sync_lander_steps_per_s']:>12,.0f} lander-steps/s")
    print(f"  ratio: {r['ratio']:.2f}x (target >= 3x)")


if __name__ == "__main__":
    main()


LL = "cskill/LunarLander-v0"


def bench_lunar_lander(n: int = 64, steps: int = 300) -> dict[str, float]:
    """Lander-steps per second: the batched LunarLander vs Gymnasium's SyncVectorEnv of single envs."""
    from gymnasium.vector import SyncVectorEnv

    acts = np.random.default_rng(0).integers(0, 4, (steps, n))
    fast_env = gymnasium.make_vec(LL, num_envs=n, vectorization_mode="vector_entry_point")
    slow_env = SyncVectorEnv([lambda: gymnasium.make(LL) for _ in range(n)])
    rates = {}
    for name, env in (("vector", fast_env), ("sync", slow_env)):
        env.reset(seed=0)

        def run(env=env):
            for t in range(steps):
                env.step(acts[t])

        rates[name] = _rate(run, n * steps)
    return {"landers": n, "vector_lander_steps_per_s": rates["vector"], "sync_lander_steps_per_s": rates["sync"],
            "ratio": rates["vector"] / rates["sync"]}
