"""Gymnasium's passive env checker, made safe for a refused first reset.

``gymnasium.make`` wraps every env in ``PassiveEnvChecker``, which marks its first reset
as checked before calling it. When that reset is refused (a NaN or out-of-range parameter
raises ``ValueError``), the checker keeps no reset data, and the first step after the next,
valid, reset fails inside the checker with a ``TypeError``. :class:`ResetSafeEnvChecker` runs
the same checks but counts a first reset as checked only once it returned. The ids of this
package are registered with Gymnasium's checker off and this one on, as the lowest wrapper,
where Gymnasium puts its own.
"""

from __future__ import annotations

from typing import Any

from gymnasium.utils.passive_env_checker import env_reset_passive_checker
from gymnasium.wrappers import PassiveEnvChecker


class ResetSafeEnvChecker(PassiveEnvChecker):
    """``PassiveEnvChecker`` whose first-reset check is retried after a reset that raised."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self.checked_reset:
            return self.env.reset(seed=seed, options=options)
        data = env_reset_passive_checker(self.env, seed=seed, options=options)  # raises: not yet checked
        self.checked_reset, self._previous_data = True, data
        return data


def _checked(cls_path: str):
    module, _, name = cls_path.partition(":")

    def make(**kwargs):
        import importlib

        return ResetSafeEnvChecker(getattr(importlib.import_module(module), name)(**kwargs))

    return make


flappy_ball = _checked("envs.flappy_ball.env:FlappyBallEnv")
lunar_lander = _checked("envs.lunar_lander.env:LunarLanderEnv")
driving = _checked("envs.driving.env:DrivingEnv")
