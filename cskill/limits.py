"""Size bounds checked before anything is allocated: a study's grid against this machine's memory, an agent's
size before it is built."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cskill.config import DomainConfig


def memory_available() -> int:
    """Bytes of memory this machine can still give (Linux's MemAvailable; else the physical memory)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


STUDY_BYTES_PER_EPISODE = 64  # the task set's row (parameters, seed) and the bookkeeping of one episode
STUDY_BYTES_PER_PLAY = 160  # one network's row of the per-episode table and its statistics


def study_size(
    d: DomainConfig, steps: int | None = None, episodes: int | None = None, networks: int = 1
) -> tuple[int, int]:
    """(episodes, estimated bytes) of a study of ``networks`` networks on the domain's grid (``steps`` per axis
    overrides the domain's; ``episodes`` per point too), in Python integers (no overflow)."""
    points = 1
    for p in d.parameters.values():
        points *= int(steps or p.grid_steps)
    n = points * int(episodes or d.general_episodes) * max(1, len(d.study_variants))
    plays = n * max(1, len(next(iter(d.episode_variants.values()), [None])))
    return n, n * (STUDY_BYTES_PER_EPISODE + 8 * len(d.parameters)) + plays * networks * STUDY_BYTES_PER_PLAY


def study_size_errors(d: DomainConfig, steps: int | None, episodes: int | None, networks: int, key: str) -> list[str]:
    """A message when the study would not fit in this machine's available memory (checked before allocating)."""
    n, need = study_size(d, steps, episodes, networks)
    have = memory_available()
    if need <= 0.8 * have:
        return []
    return [
        f"{key}: the study's grid would be {n:,} episodes for {networks} network(s), about {need / 2**30:,.1f} "
        f"GB, more than this machine's {have / 2**30:,.1f} GB available; lower the grid steps or the episodes "
        "per point"
    ]


MAX_AGENT_PARAMS = 50_000_000  # 200 MB of float32 weights: far beyond any policy here, well below a machine's memory


def mlp_params(sizes: list[int]) -> int:
    """Weights and biases of a dense network with these layer sizes (Python integers: no overflow)."""
    return sum(int(a) * int(b) + int(b) for a, b in zip(sizes, sizes[1:]))


def agent_size_errors(
    net_arch: list[int], n_obs: int, n_act: int, lstm: int = 0, key: str = "algo.net_arch"
) -> list[str]:
    """A message when an agent's actor and critic would be too large to build (checked before building it)."""
    sizes = [n_obs + lstm, *net_arch]
    n = 2 * mlp_params(sizes) + int(net_arch[-1] if net_arch else n_obs) * (n_act + 1) + 8 * lstm * (n_obs + lstm)
    if n <= MAX_AGENT_PARAMS:
        return []
    return [
        f"{key}: {list(net_arch)} makes an agent of about {n:,} parameters ({4 * n / 2**30:,.1f} GB), more than "
        f"the {MAX_AGENT_PARAMS:,} this package builds; use smaller hidden sizes"
    ]


MAX_EPISODES = 1_000_000  # episodes of one validation or evaluation: hours of play, megabytes of table, never more
MAX_GENE = 1e6  # genes are float32 and pass through tanh and sigmoid: a larger spread only overflows
MAX_STACK = 1024  # observations a frame-stack agent may stack
MAX_LSTM = 4096  # an agent's LSTM units
BYTES_PER_GENOME_COPY = 4 * 8  # pymoo keeps about four float64 copies of each genome (population, offspring, ...)


def episodes_errors(value: int, key: str) -> list[str]:
    """A message when a count of episodes is beyond what one run plays (checked before anything is drawn)."""
    if isinstance(value, int) and 1 <= value <= MAX_EPISODES:
        return []
    return [f"{key}={value}: must be a whole number of episodes in [1, {MAX_EPISODES:,}]"]


def evolution_size_errors(population: int, n_params: int, episodes_per_individual: int) -> list[str]:
    """A message when a generation (its genomes and its per-episode table) would not fit in this machine's
    available memory (checked before the run writes anything)."""
    need = int(population) * (int(n_params) * BYTES_PER_GENOME_COPY + int(episodes_per_individual) * 2 * 160)
    have = memory_available()
    if need <= 0.5 * have:
        return []
    return [
        f"evolution.population={population}: a generation of {population:,} genomes of {n_params:,} genes "
        f"would take about {need / 2**30:,.1f} GB, more than half of this machine's {have / 2**30:,.1f} GB "
        "available; use a smaller population"
    ]
