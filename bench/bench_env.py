"""Environment benchmark: the batched envs (Flappy Ball, LunarLander, Driving, CartPole, Pendulum) vs single envs
in a Python loop."""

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

    pym = gymnasium.make_vec(FB, num_envs=n, vectorization_mode="vector_entry_point", engine="pymunk")
    pym.reset(seed=0)

    def run_pymunk():
        for t in range(steps):
            pym.step(acts[t])

    fast = _rate(run_vec, n * steps)
    slow = _rate(run_loop, n * loop_steps)
    return {
        "balls": n,
        "vector_ball_steps_per_s": fast,
        "loop_ball_steps_per_s": slow,
        "ratio": fast / slow,
        "pymunk_engine": _rate(run_pymunk, n * steps),
    }


def bench_driving(n: int = 1000, steps: int = 300, loop_steps: int = 10) -> list[dict[str, float]]:
    """Car-steps per second of the batched driving env and of a loop of single (highway-env) envs, per track."""
    from gymnasium.vector import AutoresetMode

    from envs.driving.reference import reference_action

    out = []
    for track in ("A", "A_rev", "B"):
        rng = np.random.default_rng(0)
        params = {"alpha": rng.uniform(0.65, 1.35, n), "beta": rng.uniform(0.65, 1.35, n)}
        vec = gymnasium.make_vec(
            "cskill/Driving-v0",
            num_envs=n,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.NEXT_STEP,
            track=track,
        )
        obs, _ = vec.reset(options={"params": params})
        noise = rng.normal(0, 0.1, (steps, n, 2))

        def run_vec(obs=obs, vec=vec, noise=noise):
            for t in range(steps):
                obs, *_ = vec.step(np.clip(reference_action(obs) + noise[t], -1, 1).astype(np.float32))

        singles = [gymnasium.make("cskill/Driving-v0", track=track) for _ in range(n)]
        firsts = [
            e.reset(options={"params": {k: float(v[i]) for k, v in params.items()}})[0] for i, e in enumerate(singles)
        ]

        def run_loop(firsts=firsts, singles=singles, noise=noise):
            cur = list(firsts)
            for t in range(loop_steps):
                for i, e in enumerate(singles):
                    cur[i], _, term, trunc, _ = e.step(
                        np.clip(reference_action(cur[i]) + noise[t, i], -1, 1).astype(np.float32)
                    )
                    if term or trunc:
                        cur[i], _ = e.reset()

        run_vec()  # compile (numba caches to disk) and warm up
        fast, slow = _rate(run_vec, n * steps), _rate(run_loop, n * loop_steps)
        out.append({"track": track, "cars": n, "vector": fast, "loop": slow, "ratio": fast / slow})
    return out


def main() -> None:
    r = bench_flappy_ball()
    print(f"Flappy Ball, {r['balls']} balls, random actions, one core:")
    print(f"  vector env (vector_entry_point): {r['vector_ball_steps_per_s']:>12,.0f} ball-steps/s")
    print(f"  same, engine='pymunk' (numpy + pymunk collisions): {r['pymunk_engine']:>12,.0f} ball-steps/s")
    print(f"  {r['balls']} single envs in a loop:    {r['loop_ball_steps_per_s']:>12,.0f} ball-steps/s")
    print(f"  ratio: {r['ratio']:.1f}x (target >= 20x; vector target >= 1,000,000/s)")
    for r in bench_driving():
        print(f"Driving, track {r['track']}, {r['cars']} cars (reference controller + noise), one core:")
        print(f"  vector env (vector_entry_point): {r['vector']:>10,.0f} car-steps/s (target >= 100,000)")
        print(
            f"  {r['cars']} single envs in a loop:   {r['loop']:>10,.0f} car-steps/s; ratio {r['ratio']:.0f}x "
            "(target >= 50x)"
        )
    print("CartPole and Pendulum, one core:")
    bench_classic()
    r = bench_lunar_lander()
    print(f"LunarLander, {r['landers']} landers, random actions, one core:")
    print(f"  vector env (vector_entry_point):          {r['vector']:>10,.0f} lander-steps/s")
    print(
        f"  SyncVectorEnv of cskill/LunarLander-v0:   {r['sync']:>10,.0f} lander-steps/s"
        f"  ratio {r['ratio']:.2f}x (target >= 3x)"
    )
    print(
        f"  SyncVectorEnv of Gymnasium's LunarLander-v3: {r['sync_v3']:>7,.0f} lander-steps/s"
        f"  ratio {r['vector'] / r['sync_v3']:.2f}x"
    )
    print(
        f"  Box2D world.Step alone (same episodes):   {r['box2d_floor']:>10,.0f} lander-steps/s"
        f"  -> no batched form can beat the first baseline by more than {r['ceiling']:.2f}x"
    )


LL = "cskill/LunarLander-v0"


class TimedWorld:
    """A Box2D world whose ``Step`` adds its own duration to a shared counter."""

    def __init__(self, world, clock: list[float]):
        self.world, self.clock = world, clock

    def Step(self, *args):  # noqa: N802 (Box2D's name)
        start = time.perf_counter()
        self.world.Step(*args)
        self.clock[0] += time.perf_counter() - start


def _box2d_seconds(n: int, steps: int, acts: np.ndarray) -> float:
    """Seconds spent inside ``world.Step`` by the batched env on the benchmark's episodes."""
    from envs.lunar_lander import LunarLanderVectorEnv

    clock = [0.0]

    class Timed(LunarLanderVectorEnv):
        def _reset_one(self, i, seed, params):
            super()._reset_one(i, seed, params)
            self._worlds[i] = TimedWorld(self._worlds[i], clock)  # the world the in-memory path steps

    env = Timed(num_envs=n)
    env.reset(seed=0)
    for t in range(steps):
        env.step(acts[t])
    return clock[0]


def bench_lunar_lander(n: int = 64, steps: int = 600) -> dict[str, float]:
    """Lander-steps per second: the batched LunarLander vs ``SyncVectorEnv`` of single envs.

    Baselines: the project's own single env, and Gymnasium's LunarLander-v3
    (same physics at nominal). ``box2d_floor`` is the rate if everything but Box2D's
    ``world.Step`` on the same episodes were free: the bound on any batched form.
    """
    from gymnasium.vector import SyncVectorEnv

    acts = np.random.default_rng(0).integers(0, 4, (steps, n))
    warm = gymnasium.make_vec(LL, num_envs=1, vectorization_mode="vector_entry_point")  # its kernels, loaded
    warm.reset(seed=0), warm.step(np.zeros(1, dtype=np.int64)), warm.close()
    envs_ = {
        "vector": gymnasium.make_vec(LL, num_envs=n, vectorization_mode="vector_entry_point"),
        "sync": SyncVectorEnv([lambda: gymnasium.make(LL) for _ in range(n)]),
        "sync_v3": SyncVectorEnv([lambda: gymnasium.make("LunarLander-v3") for _ in range(n)]),
    }
    rates = {}
    for name, env in envs_.items():
        env.reset(seed=0)

        def run(env=env):
            for t in range(steps):
                env.step(acts[t])

        rates[name] = _rate(run, n * steps)
        env.close()
    floor = n * steps / _box2d_seconds(n, steps, acts)
    return {
        "landers": n,
        **rates,
        "ratio": rates["vector"] / rates["sync"],
        "box2d_floor": floor,
        "ceiling": floor / rates["sync"],
    }


if __name__ == "__main__":
    main()


def bench_classic(population: int = 96, loop_population: int = 8) -> list[dict[str, float]]:
    """One training generation of CartPole and Pendulum (the domain's tasks, the whole episodes, Context+Skill
    networks): on the batched numpy env, and on the vector form built from single envs that a domain without
    a batched env runs on (:class:`envs.physics.ParameterVectorEnv`; timed on ``loop_population`` individuals
    and scaled to ``population``, as every individual plays the same episodes). The fastest of 3 each."""
    from gymnasium.vector import AutoresetMode

    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.evaluation import engine
    from cskill.networks import count_params
    from envs.physics import ParameterVectorEnv

    out = []
    for name in ("cartpole", "pendulum"):
        domain = Domain(load_domain(name))
        genomes = np.random.default_rng(0).normal(size=(population, count_params("cs", domain.n_obs, domain.n_act)))
        genomes = genomes.astype(np.float32)
        tasks = domain.training_tasks(np.random.default_rng(0))
        engine.rollout(domain, engine.Genomes("cs", genomes[:2]), tasks)  # load the compiled kernels
        batched, steps = _best(domain, genomes, tasks)
        generic = Domain(load_domain(name))
        env_id = generic.env_id
        generic.make_vec = lambda n, mode=None, env_id=env_id: ParameterVectorEnv(  # the form without a batched env
            lambda: gymnasium.make(env_id), n, None, AutoresetMode.DISABLED
        )
        single, _ = _best(generic, genomes[:loop_population], tasks)
        scaled = single * population / loop_population
        row = {"domain": name, "batched_s": batched, "single_env_form_s": scaled, "ratio": scaled / batched}
        print(
            f"  {name}: one training generation ({population} x {tasks.n_episodes} episodes, {steps:,} env steps): "
            f"batched env {batched:.2f} s; vector form of single envs {scaled:.1f} s (timed on {loop_population} "
            f"individuals, scaled); ratio {scaled / batched:.0f}x"
        )
        out.append(row)
    return out


def _best(domain, genomes, tasks) -> tuple[float, int]:
    from cskill.evaluation import engine

    times = []
    for _ in range(3):
        start = time.perf_counter()
        table = engine.rollout(domain, engine.Genomes("cs", genomes), tasks)
        times.append(time.perf_counter() - start)
    return min(times), int(table["length"].sum())
