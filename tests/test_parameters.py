"""Parameter validation and command-line parameter parsing shared by the environments."""

import numpy as np
import pytest

from envs.flappy_ball.sim import PARAMETERS
from envs.parameters import parse_assignments, resolve_params, vector_reset_args


def test_parse_assignments_refuses_what_is_not_name_equals_number():
    assert parse_assignments([" drag = 1.5"]) == {"drag": 1.5}
    for bad in ("gravity", "gravity=", "=1.0", "gravity=abc"):
        with pytest.raises(ValueError, match="NAME=NUMBER"):
            parse_assignments([bad])


def test_resolve_broadcasts_and_fills_nominal():
    out = resolve_params(PARAMETERS, {"gravity": [0.5, 1.5]}, 2)
    np.testing.assert_array_equal(out["gravity"], [0.5, 1.5])
    np.testing.assert_array_equal(out["flap"], [-12.0, -12.0])
    with pytest.raises(ValueError, match="expected a scalar or 3 values"):
        resolve_params(PARAMETERS, {"gravity": [0.5, 1.5]}, 3)


def test_vector_reset_args_seeds():
    mask, seeds, _ = vector_reset_args(PARAMETERS, 3, 10, None)
    assert mask.all() and seeds == [10, 11, 12]
    assert vector_reset_args(PARAMETERS, 2, None, {})[1] == [None, None]
    with pytest.raises(ValueError, match="unknown reset options"):
        vector_reset_args(PARAMETERS, 2, None, {"parms": {}})


@pytest.mark.parametrize("env_id", ["cskill/FlappyBall-v0", "cskill/LunarLander-v0"])
def test_batched_envs_refuse_same_step_autoreset(env_id):
    import gymnasium
    from gymnasium.vector import AutoresetMode

    import envs  # noqa: F401

    with pytest.raises(ValueError, match="NEXT_STEP or DISABLED"):
        gymnasium.make_vec(
            env_id, num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.SAME_STEP
        )
    vec = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="Disabled")
    assert vec.metadata["autoreset_mode"] == AutoresetMode.DISABLED
