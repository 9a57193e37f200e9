"""Training benchmark: one generation of the batched engine vs the authors' loop, and where its time goes.

- Flappy Ball, both protocols (96 offspring; 192 with the parents replayed), all cores,
  against the authors' way (one env and one torch module per rollout, Python loops).
- The floor beside it, on one worker's share (its individuals x 4 tasks, the 2500
  steps of a generation): the network math alone (the fused kernel on those
  shapes; the torch ``PopulationNet`` beside it) and the env physics alone (the vector env and its episode wrapper with
  fixed actions), so the reader sees how far the whole is from the sum of its parts.
- One process's throughput with 48, 96 and 192 individuals (the case for batching
  several populations per process: it pays only while per-step fixed costs dominate).
- LunarLander: one worker's share of a generation, the whole against the time spent
  inside Box2D's ``world.Step`` on the same episodes (the policy and bookkeeping on
  top of the physics).
"""

from __future__ import annotations

import os
import resource
import time

import numpy as np
import torch

import envs  # noqa: F401
from bench.bench_env import TimedWorld
from cskill.config import EvaluatorConfig, load_domain
from cskill.domain import Domain
from cskill.evaluation import Genomes, engine, make_evaluator
from cskill.fused import FusedPopulationNet
from cskill.networks import count_params, genome_to_module


def naive_rollouts(genomes: np.ndarray, domain: Domain, tasks, n: int) -> int:
    """The authors' loop itself: their ``Game`` (``FlappyBird_4D.py``, ported line for line without pygame in
    ``tests/fb_authors_game.py``) with one torch module per rollout, its forward pass in every step; returns
    steps."""
    from gymnasium.utils import seeding

    from tests.fb_authors_game import game

    steps = 0
    params = dict(zip(tasks.names, tasks.params[0, 0]))
    for p in range(n):
        net = genome_to_module(genomes[p], "cs", 6, 2)
        net.reset_memory()

        def policy(obs, t, net=net):
            with torch.no_grad():
                return net(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1))["action"][0].numpy()

        played = game(
            policy,
            seeding.np_random(int(tasks.seeds[0, 0]))[0],
            lift=params["flap"],
            gravity=params["gravity"],
            fwd_flap=params["fwd"],
            drag=params["drag"],
        )
        steps += len(played["obs"])
    return steps


def _generation(evaluator, genomes, tasks, repeat: int = 1) -> tuple[float, int]:
    """The fastest of ``repeat`` evaluations (seconds) and its env steps."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        table = evaluator.evaluate(Genomes("cs", genomes), tasks)
        best = min(best, time.perf_counter() - start)
    return best, int(table["length"].sum())


def _share(domain: Domain, genomes: np.ndarray, tasks, backend: str, repeat: int = 3, compiled=None) -> float:
    """One worker's share in this process (``engine.rollout``), the fastest of ``repeat``."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        engine.rollout(domain, engine.Genomes("cs", genomes), tasks, backend=backend, compiled=compiled)
        best = min(best, time.perf_counter() - start)
    return best


def _network_alone(genomes: np.ndarray, tasks, steps: int, backend: str = "fused") -> float:
    """The network's steps alone on the share's shapes (fixed observations), as the engine calls them."""
    net = engine.BACKENDS[backend](genomes, "cs", 6, 2, tasks.n_tasks)
    net.reset(None)
    obs = np.random.default_rng(0).random((len(genomes) * tasks.n_tasks, 6), dtype=np.float32)
    net.act(obs)
    start = time.perf_counter()
    for _ in range(steps):
        net.act(obs)
    return time.perf_counter() - start


def _env_alone(domain: Domain, genomes: np.ndarray, tasks) -> float:
    """The share's vector env and episode wrapper with fixed actions (the engine without the network)."""
    from envs.wrappers import EpisodeSchedule, GroupEpisodesByTaskVector

    P, T, E = len(genomes), tasks.n_tasks, tasks.seeds.shape[1]
    schedule = EpisodeSchedule(
        tasks.names,
        np.tile(tasks.params, (P, 1, 1)),
        np.tile(tasks.seeds, (P, 1)),
        np.tile(np.arange(T)[:, None], (P, E)),
    )
    env = GroupEpisodesByTaskVector(engine.make_vector_env(domain, P * T), schedule)
    action = np.zeros((P * T, 2), dtype=bool)
    action[::3, 0] = True
    start = time.perf_counter()
    env.reset()
    while not env.all_done:
        env.step(action)
    return time.perf_counter() - start


def _ray_generation(domain: Domain, genomes: np.ndarray, tasks, actors: int) -> tuple[float, int] | None:
    """The paper generation on Ray actors of a local cluster (same jobs as the process evaluator)."""
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # loopback only
    try:
        from cskill.evaluation.ray_evaluator import RayEvaluator
    except ImportError:
        return None
    ev = RayEvaluator(domain, num_actors=actors)
    try:
        ev.evaluate(Genomes("cs", genomes), tasks)  # actors up, kernels loaded
        return _generation(ev, genomes, tasks, repeat=3)
    finally:
        ev.close()


def trainer_generation(protocol: str, generations: int = 10, workers: int = 0, compiled: bool = True) -> float:
    """A whole training generation as ``train.py`` runs it (ask, evaluate, tell, the per-episode table,
    TensorBoard, the checkpoint): a real run of the Trainer, the median gap between its per-generation tables
    (written once per generation), its first gap left out (workers starting)."""
    import tempfile
    from pathlib import Path

    from cskill.config import Protocol, TrainConfig
    from cskill.trainer import Trainer

    cfg = TrainConfig(domain=load_domain("fb"), protocol=Protocol(protocol), workers=workers, validation_episodes=4)
    cfg.evolution.generations, cfg.stop_early, cfg.log.progress = generations, False, False
    cfg.evaluator.compiled_loop = compiled
    with tempfile.TemporaryDirectory() as d:
        Trainer(cfg, Path(d) / "run").run()
        times = sorted(f.stat().st_mtime for f in (Path(d) / "run" / "tables").glob("gen_*.npz"))
    return float(np.median(np.diff(times)[1:]))


def bench_flappy_ball(naive_sample: int = 6) -> None:
    torch.set_num_threads(1)
    domain = Domain(load_domain("fb"))
    workers = os.cpu_count() or 1
    genomes = np.random.default_rng(0).normal(size=(192, count_params("cs", 6, 2))).astype(np.float32)
    tasks = domain.training_tasks(np.random.default_rng(0))
    rows = {}
    for on in (True, False):  # the compiled rollout loop (the default), then step by step: the same numbers
        evaluator = make_evaluator(domain, 0, EvaluatorConfig(compiled_loop=on))
        evaluator.evaluate(Genomes("cs", genomes[:96]), tasks)  # every worker up, its compiled kernels and loop loaded
        for name, P in (("paper (96 offspring)", 96), ("fair (192: parents replayed)", 192)):
            rows[name + ("" if on else ", step by step")] = _generation(evaluator, genomes[:P], tasks, repeat=3)
        evaluator.close()
    ray_row = _ray_generation(domain, genomes[:96], tasks, workers)
    if ray_row:
        rows["paper on Ray (local cluster)"] = ray_row
    slow = authors_loop_rate(domain, genomes, tasks, naive_sample)
    print(
        f"Flappy Ball generation, CS, 4 tasks x 5 episodes x 500 steps per individual, {workers} workers "
        "(fastest of 3):"
    )
    for name, (seconds, n) in rows.items():
        print(
            f"  {name:<30} {n / seconds:>12,.0f} rollout-steps/s, {seconds:.2f} s per generation, "
            f"{n / seconds / slow:.0f}x the authors' loop (target >= 1000x)"
        )
    print(
        f"  the authors' loop (their Game and one torch module per rollout, {naive_sample} rollouts, fastest of 3): "
        f"{slow:>8,.0f} rollout-steps/s"
    )
    for protocol, on in (("paper", True), ("fair", True), ("paper", False)):
        n = rows[next(k for k in rows if k.startswith(protocol))][1]
        whole = trainer_generation(protocol, generations=14 if on else 10, compiled=on)
        print(
            f"  the whole training generation as train.py runs it, {protocol} protocol"
            f"{'' if on else ', step by step'} (ask, evaluate, tell, table, TensorBoard, checkpoint; median gap): "
            f"{whole:.2f} s, {n / whole:,.0f} rollout-steps/s, {n / whole / slow:.0f}x the authors' loop "
            "(target >= 1000x)"
        )
    share = genomes[: 96 // workers]
    _share(domain, share[:2], tasks, "torch", 1)  # load the compiled kernels in this process too
    _share(domain, share[:2], tasks, "fused", 1, compiled=True)
    _share(domain, share[:2], tasks, "fused", 1, compiled=False)
    stepwise, whole_torch = _share(domain, share, tasks, "fused", compiled=False), _share(domain, share, tasks, "torch")
    whole = _share(domain, share, tasks, "fused", compiled=True)
    net_s, net_torch = _network_alone(share, tasks, 5 * 500), _network_alone(share, tasks, 5 * 500, "torch")
    env_s = _env_alone(domain, share, tasks)
    print(
        f"  one worker's share of the paper generation ({len(share)} individuals x 4 tasks, 2500 steps, "
        "in this process):"
    )
    print(
        f"    whole, compiled loop {whole:.2f} s; step by step {stepwise:.2f} s ({stepwise / whole:.1f}x); "
        f"network math alone {net_s:.2f} s + env physics and episode wrapper alone {env_s:.2f} s (both step by step)"
    )
    print(
        f"    against the sum of those parts, {net_s + env_s:.2f} s: the compiled loop is "
        f"{whole / (net_s + env_s):.2f}x it, step by step {stepwise / (net_s + env_s):.2f}x"
    )
    print(
        f"    with the torch network instead of the fused one (backend=torch): whole {whole_torch:.2f} s, "
        f"network alone {net_torch:.2f} s ({net_torch / net_s:.1f}x the fused kernel's)"
    )
    sizes = {P: 5 * 500 * 4 * P / _share(domain, genomes[:P], tasks, "fused", 2) for P in (48, 96, 192)}
    print(
        "  one process, more individuals per step (as several populations batched together would be): "
        + ", ".join(f"{P}: {v:,.0f}" for P, v in sizes.items())
        + " rollout-steps/s"
    )


def bench_lunar_lander(population: int = 48) -> None:
    """One worker's share of an LL paper generation: the whole vs what Box2D and Gymnasium's code cost.

    Timed on the same episodes (the fastest of 3 timed runs): ``world.Step``; the resets (a new Box2D world, terrain,
    hull, legs and joints for every episode, as Gymnasium's ``reset`` builds them, then one step);
    the network alone (the fused kernel's ``act``). The rest is our env's per-lander Box2D
    calls (impulses, state reads) and the vectorized arithmetic, the episode wrapper and
    the engine.
    """
    from envs.lunar_lander import body_memory
    from envs.lunar_lander.env import LunarLanderEnv
    from envs.lunar_lander.vector import LunarLanderVectorEnv

    clock, resets, net_clock = [0.0], [0.0], [0.0]
    original, original_reset = LunarLanderVectorEnv._reset_one, LunarLanderEnv._start
    original_net = FusedPopulationNet.act

    def timed_reset(self, i, seed, params):
        original(self, i, seed, params)
        self._worlds[i] = TimedWorld(self._worlds[i], clock)  # the world the in-memory path steps

    def timed_gym_reset(self, *args, **kwargs):
        start = time.perf_counter()
        out = original_reset(self, *args, **kwargs)
        resets[0] += time.perf_counter() - start
        return out

    def timed_net(self, obs):
        start = time.perf_counter()
        out = original_net(self, obs)
        net_clock[0] += time.perf_counter() - start
        return out

    domain = Domain(load_domain("ll"))
    genomes = np.random.default_rng(0).normal(size=(population, count_params("cs", 8, 4))).astype(np.float32)
    tasks = domain.training_tasks(np.random.default_rng(0))
    engine.rollout(domain, engine.Genomes("cs", genomes[:2]), tasks)  # load the compiled kernels
    plain = []
    for _ in range(3):  # the fastest of 3
        start = time.perf_counter()
        table = engine.rollout(domain, engine.Genomes("cs", genomes), tasks)
        plain.append(time.perf_counter() - start)
    plain = min(plain)
    LunarLanderVectorEnv._reset_one, LunarLanderEnv._start, FusedPopulationNet.act = (
        timed_reset,
        timed_gym_reset,
        timed_net,
    )
    try:
        runs = []
        for _ in range(3):  # the parts of the fastest of 3 timed runs
            clock[0] = resets[0] = net_clock[0] = 0.0
            start = time.perf_counter()
            engine.rollout(domain, engine.Genomes("cs", genomes), tasks)
            runs.append((time.perf_counter() - start, clock[0], resets[0], net_clock[0]))
        timed, clock[0], resets[0], net_clock[0] = min(runs)
    finally:
        LunarLanderVectorEnv._reset_one, LunarLanderEnv._start, FusedPopulationNet.act = (
            original,
            original_reset,
            original_net,
        )
    steps, episodes = int(table["length"].sum()), len(table["length"])
    scale = plain / timed  # the timers' own cost taken out proportionally
    box2d, reset, net = clock[0] * scale, resets[0] * scale, net_clock[0] * scale
    rest = plain - box2d - reset - net
    print(
        f"LunarLander generation share, CS, {population} individuals x 3 tasks x 5 episodes, one worker: "
        f"{steps:,} lander-steps ({episodes} episodes) in {plain:.2f} s (fastest of 3)"
    )
    print(
        f"  inside Box2D's world.Step: {box2d:.2f} s; policy, engine and bookkeeping on top: "
        f"{plain - box2d:.2f} s = {100 * (plain - box2d) / box2d:.0f} % of it (target <= 50 %)"
    )
    print(
        f"  of which the resets (a new Box2D world per episode, as Gymnasium's reset builds it) {reset:.2f} s, "
        f"the network alone {net:.2f} s, the rest (per-lander Box2D calls, arithmetic, wrapper, engine) {rest:.2f} s; "
        f"without the resets the policy and bookkeeping are {100 * (net + rest) / box2d:.0f} % of world.Step"
    )
    swig, known = [], body_memory.available
    body_memory.available = lambda: False  # the same share through pybox2d's SWIG calls (the envs' fallback)
    try:
        for _ in range(3):
            start = time.perf_counter()
            engine.rollout(domain, engine.Genomes("cs", genomes), tasks)
            swig.append(time.perf_counter() - start)
    finally:
        body_memory.available = known
    swig = min(swig)
    print(
        f"  the same share with the hulls read and pushed through pybox2d's SWIG calls instead of their memory: "
        f"{swig:.2f} s; in memory it takes {plain / swig:.2f}x that ({100 * (swig - box2d) / box2d:.0f} % on top "
        "of world.Step through SWIG)"
    )


def bench_driving() -> None:
    """One training generation of the driving domain on all cores: 96 individuals x 12 tasks x 2 tracks."""
    domain = Domain(load_domain("drive"))
    workers = os.cpu_count() or 1
    genomes = np.random.default_rng(0).normal(0, 1, (96, count_params("cs", 5, 2))).astype(np.float32)
    tasks = domain.training_tasks(np.random.default_rng(1))
    evaluator = make_evaluator(domain, workers)
    try:
        _generation(evaluator, genomes[:4], tasks)  # start the workers, compile
        seconds, steps = _generation(evaluator, genomes, tasks)
    finally:
        evaluator.close()
    print(
        f"Driving generation, CS, 96 individuals x 12 tasks x 2 tracks (random genomes), {workers} workers: "
        f"{seconds:.2f} s, {steps:,} car-steps ({steps / seconds:,.0f}/s; target <= 10 s)"
    )


def authors_loop_rate(domain: Domain, genomes: np.ndarray, tasks, sample: int = 6) -> float:
    """The authors' loop's rollout-steps/s, the fastest of 3 (as every fast path here)."""
    best = 0.0
    for _ in range(3):
        start = time.perf_counter()
        steps = naive_rollouts(genomes, domain, tasks, sample)
        best = max(best, steps / (time.perf_counter() - start))
    return best


def bench_trainer(runs: int = 3, evaluations: int = 10) -> None:
    """The whole training generation against its evaluation alone, ``runs`` times side by side: Flappy Ball, the
    paper protocol, 96 offspring, every core. Evaluation alone is the median of ``evaluations`` evaluations of one
    population on one generation's tasks (workers warm); the trainer's is :func:`trainer_generation`'s median gap.
    Target: the trainer within 1.15x of its evaluation, >= 1000x the authors' loop, in the median of the runs."""
    torch.set_num_threads(1)
    domain = Domain(load_domain("fb"))
    genomes = np.random.default_rng(0).normal(size=(96, count_params("cs", 6, 2))).astype(np.float32)
    tasks = domain.training_tasks(np.random.default_rng(0))
    slow = authors_loop_rate(domain, genomes, tasks)
    ratios, factors = [], []
    print(f"Flappy Ball, paper protocol, 96 offspring x 4 tasks x 5 episodes, {os.cpu_count()} workers:")
    for r in range(runs):
        evaluator = make_evaluator(domain, 0, EvaluatorConfig())
        evaluator.evaluate(Genomes("cs", genomes), tasks)  # workers up, kernels loaded
        times = []
        for _ in range(evaluations):
            start = time.perf_counter()
            table = evaluator.evaluate(Genomes("cs", genomes), tasks)
            times.append(time.perf_counter() - start)
        evaluator.close()
        alone, n = float(np.median(times)), int(table["length"].sum())
        whole = trainer_generation("paper", generations=24)
        ratios.append(whole / alone)
        factors.append(n / whole / slow)
        print(
            f"  run {r + 1}: evaluation alone {alone:.3f} s, the whole training generation {whole:.3f} s: "
            f"{whole / alone:.2f}x its evaluation; {factors[-1]:.0f}x the authors' loop"
        )
    print(
        f"  median of {runs}: the trainer {np.median(ratios):.2f}x its evaluation (target <= 1.15x), "
        f"{np.median(factors):.0f}x the authors' loop ({slow:,.0f} rollout-steps/s; target >= 1000x)"
    )


def main() -> None:
    bench_driving()
    bench_flappy_ball()
    bench_trainer()
    peak = (
        max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
        / 1024
    )
    print(f"  peak RSS per process {peak:.0f} MB")
    bench_lunar_lander()


if __name__ == "__main__":
    main()
