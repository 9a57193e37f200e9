"""The fast path's contract: what a batched env offers a compiled rollout loop.

A batched env (a Gymnasium ``VectorEnv`` whose sub-envs step together) may let a compiled loop step it for many
steps with no Python in between: the loop runs the policy's networks and the env's step, both compiled with
numba, until an episode can end. The env offers this by implementing :class:`CompiledEnv`; the episode wrappers
(``envs.wrappers``' ``run_compiled``) ask for it before each stretch of steps, and a player that can run such a
loop (a :class:`CompiledRunner`) plays it. Nothing else is needed: an env without ``compiled`` is stepped one
step at a time, with the same numbers.

To implement it for an env with ``MultiBinary`` actions:

1. Write the step as a numba function ``step(actions, moving, state)``: ``actions`` int8 (n, n_act) of 0 and 1,
   ``moving`` bool (n,) the sub-envs whose episode is under way (the others must not change), ``state`` a tuple
   of arrays holding everything the step reads and writes. The step writes each sub-env's reward of this step
   to ``state[REWARDS]`` (float64, (n,)) and its observation after the step to ``state[OBS]`` (float32,
   (n, n_obs)); every other entry is the env's own business.
2. Give the env a method ``compiled()`` that returns a :class:`CompiledStep` (or None when it cannot be
   stepped so now: no episode under way, an autoreset mode that restarts sub-envs by itself), with ``steps``
   the number of steps every moving sub-env can take before its episode can end (the loop takes one fewer;
   the ordinary ``step`` then ends the episodes and does the bookkeeping).
3. After the loop the env's ordinary ``step`` and observations must continue from what the compiled steps
   wrote, as if each had been an ordinary step.

Flappy Ball (``envs.flappy_ball``) is the example: its ``FlappyBallVectorEnv.compiled`` and the state of
``FusedFlappyBallSim``. A test binds the compiled loop's tables to the step-by-step engine's, column for column.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

OBS = -1  # state[OBS]: the observations after the step, float32 (n, n_obs)
REWARDS = -2  # state[REWARDS]: this step's rewards, float64 (n,)


class CompiledStep(NamedTuple):
    """A batched env's offer to a compiled loop (see the module's text)."""

    step: Callable[[np.ndarray, np.ndarray, tuple], None]  # numba-compiled step(actions, moving, state)
    state: tuple  # the step's arrays; state[REWARDS] and state[OBS] as above
    moving: np.ndarray  # bool (n,): the sub-envs whose episode is under way
    steps: int  # steps every moving sub-env can take before its episode can end


@runtime_checkable
class CompiledEnv(Protocol):
    """A batched env that a compiled loop can step (its ``unwrapped`` env implements this)."""

    def compiled(self) -> CompiledStep | None: ...


class CompiledRunner(Protocol):
    """A policy's compiled loop: ``k`` steps of the env's ``offer`` from observations ``obs0`` (float32 (n,
    n_obs)), each step's reward of the ``active`` sub-envs (bool (n,)) added to ``returns`` (float64 (n,));
    returns the steps done (fewer than k only when the policy cannot act; it raises then)."""

    def __call__(
        self, k: int, offer: CompiledStep, obs0: np.ndarray, returns: np.ndarray, active: np.ndarray
    ) -> int: ...
