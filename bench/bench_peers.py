"""`python -m bench peers`: this package beside the libraries a user would pick instead, on the same work.

The work: one generation's evaluation of 96 Context+Skill networks (an LSTM cell of 10, a Skill MLP 10-5, a
Controller of 20: 1,107 parameters on CartPole, 1,254 on LunarLander), each on its domain's training episodes
(CartPole: 5 tasks x 10 = 50 episodes, LunarLander: 3 x 5 = 15), physics set per episode from the training
ranges, whole episodes. The networks are a committed trained network with small noise (so that CartPole's
episodes last their 500 steps on every side, as a good population's do); evaluation only, every side at its
best CPU settings, compilation and warm-up excluded (reported apart), the fastest of 3 (EvoTorch, by far
the slowest, timed once after its warm-up). Each peer runs in its own process:

- ``jax``: gymnax's ``CartPole-v1`` and a plain-JAX network, ``jit``/``vmap`` over individuals and episodes and
  ``lax.scan`` over steps (what evosax hands its population to), on one XLA device and on two (``pmap``);
- ``evotorch``: EvoTorch's ``VecGymNE`` with the network as a ``torch.nn.Module``, on Gymnasium's vector
  CartPole (numpy, physics arrays redrawn per episode) and on this package's LunarLander single envs (the same
  Box2D) in a synchronous vector env;
- this package: ``make_evaluator`` with one process per core, as ``train.py`` runs it.

The floor on CartPole: this package's network kernel alone on the same slot-steps (LunarLander's, Box2D's
``world.Step`` alone, is ``make bench``'s). Needs the ``peers`` extra (``pip install '.[peers]'``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PEERS = ("evotorch", "jax", "evosax", "gymnax")
POPULATION = 96
# the Context+Skill module's parameters in EvoTorch's flat order (its module's parameters()), and their names in
# the plain-JAX peer's parameter dict
STATE_KEYS = (
    "context.weight_ih",
    "context.bias_ih",
    "context.weight_hh",
    "context.bias_hh",
    "skill.0.weight",
    "skill.0.bias",
    "skill.2.weight",
    "skill.2.bias",
    "controller.0.weight",
    "controller.0.bias",
    "controller.2.weight",
    "controller.2.bias",
)
JAX_NAMES = ("w_ih", "b_ih", "w_hh", "b_hh", "s0", "sb0", "s2", "sb2", "c0", "cb0", "c2", "cb2")
NETWORKS = {"cartpole": "results/cartpole/cs_seed0/network.pt", "ll": "results/ll/cs_seed0/network.pt"}
RANGES = {  # Gymnasium's attribute names; the training ranges of conf/domain/cartpole.yaml
    "gravity": (7.84, 11.76),
    "masscart": (0.8, 1.2),
    "masspole": (0.08, 0.12),
    "length": (0.4, 0.6),
    "force_mag": (8.0, 12.0),
}


def missing() -> list[str]:
    return [p for p in PEERS if importlib.util.find_spec(p) is None]


def genomes(domain_name: str) -> np.ndarray:
    """The population: a committed trained network's genome and 95 copies with noise (sd 0.01)."""
    from cskill.network_file import read_network

    g = read_network(ROOT / NETWORKS[domain_name]).genome
    noise = np.random.default_rng(0).normal(0.0, 0.01, (POPULATION - 1, len(g)))
    return np.concatenate([g[None], g[None] + noise]).astype(np.float32)


def _modules(domain_name: str):
    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.networks import genome_to_module

    d = Domain(load_domain(domain_name))
    return d, [genome_to_module(g, "cs", d.n_obs, d.n_act) for g in genomes(domain_name)]


# ------------------------------------------------------------------ this package
def ours(domain_name: str) -> dict:
    import torch

    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.evaluation import Genomes, make_evaluator

    torch.set_num_threads(1)
    d = Domain(load_domain(domain_name))
    pop, tasks = genomes(domain_name), d.training_tasks(np.random.default_rng(0))
    ev = make_evaluator(d, 0)
    try:
        start = time.perf_counter()
        ev.evaluate(Genomes("cs", pop), tasks)  # workers up, kernels loaded
        warm = time.perf_counter() - start
        best, table = _best(lambda: ev.evaluate(Genomes("cs", pop), tasks))
    finally:
        ev.close()
    return {"seconds": best, "warmup": warm, "steps": int(table["length"].sum()), "episodes": len(table["length"])}


def _best(fn, repeat: int = 3):
    best, out = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def kernel_floor(steps: int, slots: int) -> float:
    """This package's network kernel alone (``FusedPopulationNet.act``) on ``steps`` slot-steps of CartPole's
    shapes: the part of a step no env is in."""
    from cskill.fused import FusedPopulationNet

    pop = genomes("cartpole")
    n_tasks = slots // POPULATION
    net = FusedPopulationNet(pop, "cs", 4, 2, n_tasks)
    obs = np.random.default_rng(0).normal(0, 0.1, (POPULATION * n_tasks, 4)).astype(np.float32)
    net.act(obs)
    k = max(1, steps // (POPULATION * n_tasks))
    best, _ = _best(lambda: [net.act(obs) for _ in range(k)])
    return best


# ------------------------------------------------------------------ JAX (gymnax)
def jax_cartpole(devices: int) -> dict:
    os.environ["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    import gymnax
    import jax
    import jax.numpy as jnp

    d, modules = _modules("cartpole")
    tasks = d.training_tasks(np.random.default_rng(0))
    phys = tasks.params.reshape(-1, tasks.params.shape[-1])  # (50, 5): gravity, masscart, masspole, length, force
    names = dict(zip(JAX_NAMES, STATE_KEYS))
    params = {k: jnp.asarray(np.stack([m.state_dict()[v].numpy() for m in modules])) for k, v in names.items()}
    env, base = gymnax.make("CartPole-v1")
    steps = int(base.max_steps_in_episode)

    def net(p, obs, h, c):
        i, f, g, o = jnp.split(p["w_ih"] @ obs + p["b_ih"] + p["w_hh"] @ h + p["b_hh"], 4)
        c = jax.nn.sigmoid(f) * c + jax.nn.sigmoid(i) * jnp.tanh(g)
        h = jax.nn.sigmoid(o) * jnp.tanh(c)
        s = jnp.tanh(p["s2"] @ jnp.tanh(p["s0"] @ obs + p["sb0"]) + p["sb2"])
        return jnp.tanh(p["c2"] @ jnp.tanh(p["c0"] @ jnp.concatenate([h, s]) + p["cb0"]) + p["cb2"]), h, c

    def episode(p, ph, key):
        g, mc, mp, length, fm = ph  # gymnax's EnvParams carry the derived masses too: set with the others
        ep = base.replace(
            gravity=g,
            masscart=mc,
            masspole=mp,
            total_mass=mc + mp,
            length=length,
            polemass_length=mp * length,
            force_mag=fm,
        )
        obs, state = env.reset_env(key, ep)

        def step(carry, k):
            obs, state, h, c, alive, n = carry
            a, h, c = net(p, obs, h, c)
            obs, state, _, done, _ = env.step_env(k, state, jnp.argmax(a), ep)
            return (obs, state, h, c, alive & ~done, n + alive), None

        z = jnp.zeros(10)
        carry = (obs, state, z, z, jnp.bool_(True), jnp.int32(0))
        return jax.lax.scan(step, carry, jax.random.split(key, steps))[0][-1]

    pop = jax.vmap(jax.vmap(episode, in_axes=(None, 0, 0)), in_axes=(0, None, None))
    keys = jax.random.split(jax.random.PRNGKey(0), len(phys))
    phys = jnp.asarray(phys, jnp.float32)
    if devices == 1:
        fn, args = jax.jit(pop), (params, phys, keys)
    else:
        shard = jax.tree.map(lambda x: x.reshape((devices, POPULATION // devices) + x.shape[1:]), params)
        fn, args = jax.pmap(pop, in_axes=(0, None, None)), (shard, phys, keys)
    start = time.perf_counter()
    fn(*args).block_until_ready()
    warm = time.perf_counter() - start
    best, n = _best(lambda: fn(*args).block_until_ready())
    return {
        "seconds": best,
        "warmup": warm,
        "steps": int(np.asarray(n).sum()),
        "slot_steps": POPULATION * len(phys) * steps,
        "devices": devices,
    }


# ------------------------------------------------------------------ EvoTorch
def _cs_module(n_obs: int, n_act: int):
    import torch
    from torch import nn

    class CS(nn.Module):
        """Context+Skill as EvoTorch evolves it: its LSTM cell as two linear maps (torch.func's vmap has no rule
        for ``nn.LSTMCell``), the same 4 x 10 gates and parameters."""

        def __init__(self):
            super().__init__()
            self.ih, self.hh = nn.Linear(n_obs, 40), nn.Linear(10, 40)
            self.skill = nn.Sequential(nn.Linear(n_obs, 10), nn.Tanh(), nn.Linear(10, 5), nn.Tanh())
            self.controller = nn.Sequential(nn.Linear(15, 20), nn.Tanh(), nn.Linear(20, n_act), nn.Tanh())

        def forward(self, x, h=None):
            if h is None:
                z = torch.zeros(x.shape[:-1] + (10,), dtype=x.dtype)
                h = (z, z.clone())
            i, f, g, o = (self.ih(x) + self.hh(h[0])).chunk(4, -1)
            c = torch.sigmoid(f) * h[1] + torch.sigmoid(i) * torch.tanh(g)
            hh = torch.sigmoid(o) * torch.tanh(c)
            return self.controller(torch.cat([hh, self.skill(x)], -1)), (hh, c)

    return CS()


def _evotorch_solutions(modules) -> np.ndarray:
    """The population as EvoTorch's flat vectors (its module's parameter order) from this package's modules."""
    return np.stack([np.concatenate([m.state_dict()[k].numpy().ravel() for k in STATE_KEYS]) for m in modules])


def _cartpole_vector(num_envs: int, **_):
    import gymnasium
    from gymnasium.vector import VectorWrapper

    class Physics(VectorWrapper):
        """Gymnasium's vector CartPole with its physics as arrays (one value per sub-env), redrawn from the
        training ranges at each sub-env's new episode (its step broadcasts them)."""

        def __init__(self, env):
            super().__init__(env)
            self.rng = np.random.default_rng(0)
            for k in RANGES:
                setattr(env.unwrapped, k, np.full(env.num_envs, float(getattr(env.unwrapped, k))))

        def _draw(self, mask):
            u = self.env.unwrapped
            for k, (lo, hi) in RANGES.items():
                getattr(u, k)[mask] = self.rng.uniform(lo, hi, int(mask.sum()))
            u.total_mass = u.masspole + u.masscart
            u.polemass_length = u.masspole * u.length

        def reset(self, **kw):
            self._draw(np.ones(self.num_envs, bool))
            return self.env.reset(**kw)

        def step(self, actions):
            if self.env.unwrapped.prev_done.any():
                self._draw(self.env.unwrapped.prev_done.copy())
            return self.env.step(actions)

    return Physics(gymnasium.make_vec("CartPole-v1", num_envs=num_envs, vectorization_mode="vector_entry_point"))


def _ll_vector(num_envs: int, **_):
    import gymnasium

    import envs  # noqa: F401  (registers cskill/LunarLander-v0)
    from envs.wrappers import PerturbParameters, task_sampler

    ranges = {"main": (18.0, 22.0), "side": (0.9, 1.1), "mass": (7.2, 8.8)}

    def one(i):
        def make():
            env = gymnasium.make("cskill/LunarLander-v0")
            return PerturbParameters(env, sampler=task_sampler(ranges, 5), seed=i)

        return make

    return gymnasium.vector.SyncVectorEnv([one(i) for i in range(num_envs)])


def evotorch(domain_name: str, actors: int) -> dict:
    import torch
    from evotorch.neuroevolution import VecGymNE

    torch.set_num_threads(1)
    d, modules = _modules(domain_name)
    episodes = d.training_tasks(np.random.default_rng(0)).n_episodes
    make = _cartpole_vector if domain_name == "cartpole" else _ll_vector
    problem = VecGymNE(
        make, _cs_module(d.n_obs, d.n_act), num_episodes=episodes, num_actors=actors if actors > 1 else None
    )
    batch = problem.generate_batch(POPULATION)
    batch.set_values(torch.as_tensor(_evotorch_solutions(modules)))
    start = time.perf_counter()
    problem.evaluate(batch)
    warm = time.perf_counter() - start
    best, _ = _best(lambda: problem.evaluate(batch), repeat=1)  # once after the warm-up: it is the slowest side
    steps = int(problem.status.get("total_interaction_count", 0))
    return {"seconds": best, "warmup": warm, "interactions_so_far": steps, "actors": actors}


# ------------------------------------------------------------------ the table
def _in_process(call: str) -> dict:
    """One measurement in its own interpreter (its threads, XLA flags and imports its own)."""
    code = f"import json, bench.bench_peers as b; print('RESULT', json.dumps(b.{call}))"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    for line in res.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{call} failed:\n{res.stderr[-3000:]}")


def main() -> list[dict]:
    gone = missing()
    if gone:
        print(f"the peer bench needs {', '.join(gone)}: pip install '.[peers]' (evotorch, jax, evosax, gymnax)")
        return []
    workers = os.cpu_count() or 1
    rows = []
    mine = _in_process('ours("cartpole")')
    floor = _in_process(f"kernel_floor({mine['steps']}, {POPULATION * 50})")
    peers = {
        "JAX (gymnax), 1 device": _in_process("jax_cartpole(1)"),
        f"JAX (gymnax), {workers} devices (pmap)": _in_process(f"jax_cartpole({workers})"),
        "EvoTorch VecGymNE, 1 process": _in_process('evotorch("cartpole", 1)'),
        f"EvoTorch VecGymNE, {workers} Ray actors": _in_process(f'evotorch("cartpole", {workers})'),
    }
    rows.append(_print("CartPole", mine, peers, floor, "this package's network kernel alone", workers))
    mine = _in_process('ours("ll")')
    peers = {
        "EvoTorch VecGymNE, 1 process": _in_process('evotorch("ll", 1)'),
        f"EvoTorch VecGymNE, {workers} Ray actors": _in_process(f'evotorch("ll", {workers})'),
    }
    rows.append(_print("LunarLander", mine, peers, None, "", workers))
    return rows


def _print(domain: str, mine: dict, peers: dict, floor: float | None, floor_name: str, workers: int) -> dict:
    fastest = min(peers, key=lambda k: peers[k]["seconds"])
    print(
        f"{domain}: one generation's evaluation, {POPULATION} Context+Skill networks x {mine['episodes'] // POPULATION}"
        f" episodes ({mine['steps']:,} env steps in this package), fastest of 3, warm-up apart:"
    )
    label = f"this package, {workers} processes"
    print(f"  {label:<42} {mine['seconds']:>8.2f} s  (warm-up {mine['warmup']:.1f} s)")
    for name, r in peers.items():
        print(
            f"  {name:<42} {r['seconds']:>8.2f} s  (warm-up {r['warmup']:.1f} s)  "
            f"package {r['seconds'] / mine['seconds']:.2f}x as fast"
        )
    if floor is not None:
        print(f"  {floor_name:<42} {floor:>8.2f} s  (the floor)")
    ratio = peers[fastest]["seconds"] / mine["seconds"]
    print(f"  against the fastest peer ({fastest}): {ratio:.2f}x (target >= 2x)")
    return {
        "domain": domain,
        "package_s": mine["seconds"],
        **{k: v["seconds"] for k, v in peers.items()},
        "ratio": ratio,
    }


if __name__ == "__main__":
    main()
