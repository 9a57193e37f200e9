"""Every random stream of a run, named in one place.

A stream is a NumPy ``SeedSequence`` entropy: a list of words that starts with the run's seed. Two lists that
differ only by trailing zeros are the same stream (``SeedSequence([s])`` and ``SeedSequence([s, 0])`` give the
same numbers), so :func:`key` strips them and :data:`TAGS` are nonzero. The values are those every committed run
was made with, so that its results reproduce; ``tests/test_streams.py`` enumerates the streams of each kind of
run over their reachable ranges and checks that no two coincide, but for the two listed in :data:`SHARED`.

Evolution (``train.py``):

- ``[seed]``: pymoo's own generator (``NSGA2.setup(seed=seed)``: selection, crossover, mutation);
- ``[seed, generation]``: generation ``generation``'s training tasks (``[seed, ALIAS, generation]`` for a
  generation whose number is a tag, so that generation 6,679 does not draw the initial population's numbers);
- ``[seed, INIT]``: the initial population;
- ``[seed, RECHECK, k]``: the k-th fresh check of the individual that met the stopping rule;
- ``[seed, VALIDATION]``: the final network's validation episodes (also a baseline's).

Gradient-RL baselines (``baseline.py``), ``start`` being the env step the run (re)starts from:

- ``[seed, ENV, index, start]``: training env ``index``'s parameter draws;
- ``[seed, ENV, start]``: the vector env's episode seeds;
- ``[seed, start]``: the policy's own generator (SB3's ``set_random_seed``) on a resume (``[seed, ALIAS, start]``
  for a start equal to a tag);
- ``[seed, CHECK, k]``: the k-th check of the policy against the stopping rule.
"""

from __future__ import annotations

import numpy as np

INIT = 0x1A17  # the initial population
VALIDATION = 0x7A11D  # the final network's validation episodes
RECHECK = 0x2EC4EC  # the fresh episode sets on which the individual that met the rule is checked again
CHECK = 0xC4EC  # a baseline's checks against the stopping rule
ENV = 0xE57  # a baseline's training envs
ALIAS = 0x6E4A  # a generation whose number is a tag draws its tasks from [seed, ALIAS, generation]
TAGS = (INIT, VALIDATION, RECHECK, CHECK, ENV, ALIAS)

# Streams that coincide by construction and are kept, as committed runs were made with them:
SHARED = (
    "pymoo's generator [seed] is generation 0's task stream [seed, 0]",
    "a baseline's env 0 at start 0 [seed, ENV, 0, 0] is its vector env's seed stream at start 0 [seed, ENV, 0]",
)


def key(words) -> tuple[int, ...]:
    """A stream's identity: its words without trailing zeros (NumPy's ``SeedSequence`` ignores them)."""
    w = [int(x) for x in words]
    while len(w) > 1 and w[-1] == 0:
        w.pop()
    return tuple(w)


def generation(seed: int, g: int) -> list[int]:
    """Generation ``g``'s training tasks."""
    return [seed, ALIAS, g] if g in TAGS else [seed, g]


def init(seed: int) -> list[int]:
    return [seed, INIT]


def recheck(seed: int, k: int) -> list[int]:
    return [seed, RECHECK, k]


def validation(seed: int) -> list[int]:
    return [seed, VALIDATION]


def baseline_env(seed: int, index: int, start: int) -> list[int]:
    return [seed, ENV, index, start]


def baseline_vec_env(seed: int, start: int) -> list[int]:
    return [seed, ENV, start]


def baseline_policy(seed: int, start: int) -> list[int]:
    return [seed, ALIAS, start] if start in TAGS else [seed, start]


def baseline_check(seed: int, k: int) -> list[int]:
    return [seed, CHECK, k]


def rng(words) -> np.random.Generator:
    """The generator of a stream."""
    return np.random.default_rng(words)


def int_seed(words) -> int:
    """A stream as one 31-bit integer seed (for libraries that take an int)."""
    return int(np.random.SeedSequence(words).generate_state(1)[0] % 2**31)
