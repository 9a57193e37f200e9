"""Bad input at the env boundary: each is refused with a clear error, in the single and the batched forms."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401
from envs.parameters import parse_assignments
from envs.wrappers import Episode, EpisodeSchedule, GroupEpisodesByTaskVector, PerturbParametersVector

FB, LL, LLC = "cskill/FlappyBall-v0", "cskill/LunarLander-v0", "cskill/LunarLanderContinuous-v0"


def vec(env_id, n, **kw):
    return gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize("action", [[np.nan, 0], [2, 0], [0, 5], [-3, 1], [1, 0, 1], [[1, 0]]])
def test_flappy_ball_single_refuses_actions_outside_multibinary(action):
    env = gymnasium.make(FB).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="MultiBinary"):
        env.step(np.array(action))


def test_flappy_ball_vector_refuses_bad_actions_and_a_flat_array():
    env = vec(FB, 3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 2\), got \(6,\)"):
        env.step(np.zeros(6, dtype=np.int8))
    with pytest.raises(ValueError, match="0 or 1, got 2"):
        env.step(np.array([[0, 1], [2, 0], [1, 1]]))
    with pytest.raises(ValueError, match="0 or 1, got nan"):
        env.step(np.array([[0, 1], [np.nan, 0], [1, 1]]))
    obs, *_ = env.step(np.array([[0, 1], [1, 0], [True, False]]))  # bools and ints are fine
    assert obs.shape == (3, 6)


def test_lunar_lander_vector_refuses_wrong_counts_and_shapes():
    env = vec(LL, 3)
    env.reset(seed=0)
    for bad in (np.zeros(4, np.int64), np.zeros(2, np.int64), np.zeros((3, 1), np.int64)):
        with pytest.raises(ValueError, match=r"shape \(3,\)"):
            env.step(bad)
    with pytest.raises(ValueError, match="integers"):
        env.step(np.zeros(3))
    cont = vec(LLC, 2)
    cont.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 2\), got \(2, 3\)"):
        cont.step(np.zeros((2, 3), np.float32))
    with pytest.raises(ValueError, match="finite"):
        cont.step(np.array([[0.0, np.nan], [0.0, 0.0]], np.float32))
    single = gymnasium.make(LLC).unwrapped
    single.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        single.step(np.array([np.inf, 0.0], np.float32))


@pytest.mark.parametrize("env_id", [FB, LL])
@pytest.mark.parametrize("n", [0, -1, 2.5])
def test_batched_envs_need_a_positive_number_of_sub_envs(env_id, n):
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        vec(env_id, n)


@pytest.mark.parametrize("env_id", [FB, LL])
def test_step_before_reset_is_refused(env_id):
    with pytest.raises(RuntimeError, match=r"reset\(\) before step\(\)"):
        gymnasium.make(env_id).unwrapped.step(np.array([0, 0]) if env_id == FB else 0)
    with pytest.raises(RuntimeError, match=r"reset\(\) before step\(\)"):
        vec(env_id, 2, autoreset_mode=AutoresetMode.DISABLED).step(
            np.zeros((2, 2), np.int8) if env_id == FB else np.zeros(2, np.int64)
        )


@pytest.mark.parametrize("env_id", [FB, LL])
def test_single_envs_refuse_unknown_reset_options_as_the_vector_envs_do(env_id):
    with pytest.raises(ValueError, match=r"unknown reset options \['gravty'\]"):
        gymnasium.make(env_id).reset(options={"gravty": 0.5})
    with pytest.raises(ValueError, match="unknown reset options"):
        vec(env_id, 2).reset(options={"gravty": 0.5})


def test_nan_parameters_are_refused_by_the_batched_path_not_replaced_by_nominal():
    names = ("flap", "fwd", "gravity", "drag")
    sch = EpisodeSchedule.from_tasks([[[Episode({"gravity": float("nan")}, 1)]]], names)
    env = GroupEpisodesByTaskVector(vec(FB, 1, autoreset_mode=AutoresetMode.DISABLED), sch)
    with pytest.raises(ValueError, match="'gravity' = nan is outside its physical range"):
        env.reset()
    # parameters an episode does not set are nominal, through an explicit mask
    sch = EpisodeSchedule.from_tasks([[[Episode({"drag": 0.5}, 1)]]], names)
    assert sch.given[0, 0].tolist() == [False, False, False, True]
    _, info = GroupEpisodesByTaskVector(vec(FB, 1, autoreset_mode=AutoresetMode.DISABLED), sch).reset()
    assert info["params"]["drag"][0] == 0.5 and info["params"]["gravity"][0] == 1.0
    sampler = lambda rng: {"gravity": float("nan")}  # noqa: E731
    with pytest.raises(ValueError, match="'gravity' = nan"):
        PerturbParametersVector(vec(FB, 2, autoreset_mode=AutoresetMode.DISABLED), sampler=sampler).reset()


def test_command_line_numbers_must_be_finite():
    for text in ("gravity=nan", "gravity=inf", "flap=-inf"):
        with pytest.raises(ValueError, match="not a finite number"):
            parse_assignments([text])


@pytest.mark.parametrize("steps", ["0", "-2", "x"])
def test_record_refuses_a_non_positive_step_count(steps, tmp_path, capsys):
    from envs.record import main

    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "a.gif"), "--steps", steps])
    assert "--steps" in capsys.readouterr().err and not (tmp_path / "a.gif").exists()


def test_baseline_without_its_libraries_says_which_extra_to_install_and_writes_nothing(tmp_path):
    """A plain ``pip install .`` has no stable-baselines3: the command refuses in one line before Hydra or the run
    writes anything. The libraries are hidden from a real subprocess by a path entry that shadows them."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    shadow = tmp_path / "shadow"
    for name in ("stable_baselines3", "sb3_contrib"):
        (shadow / name).mkdir(parents=True)
    # a namespace package without a spec origin is still found: make find_spec return None instead
    (shadow / "sitecustomize.py").write_text(
        "import importlib.util, sys\n"
        "_real = importlib.util.find_spec\n"
        "def find_spec(name, package=None):\n"
        "    return None if name.split('.')[0] in ('stable_baselines3', 'sb3_contrib') else _real(name, package)\n"
        "importlib.util.find_spec = find_spec\n"
    )
    env = {**os.environ, "PYTHONPATH": f"{shadow}{os.pathsep}{root}"}
    run = tmp_path / "run"
    res = subprocess.run(
        [sys.executable, "baseline.py", "+domain=fb", f"hydra.run.dir={run}"],
        cwd=root, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode != 0 and "pip install 'cskill[baseline]'" in res.stderr
    assert "Traceback" not in res.stderr and not run.exists()


@pytest.mark.e2e
@pytest.mark.parametrize(
    ("arg", "said"),
    [
        ("evolution.generatoins=5", "did you mean evolution.generations?"),
        ("+evolution.generatoins=5", "did you mean evolution.generations?"),  # Hydra's own hint, refused too
        ("+typo_top=1", "no setting 'typo_top'"),
        ("evolution={population:8,generatoins:1}", "did you mean evolution.generations?"),
    ],
)
def test_a_misspelt_key_never_starts_a_run(tmp_path, arg, said):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    run = tmp_path / "run"
    res = subprocess.run(
        [sys.executable, "train.py", "+domain=fb", arg, f"hydra.run.dir={run}"],
        cwd=root, env={**os.environ, "PYTHONPATH": str(root)}, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode != 0 and said in res.stderr and "Traceback" not in res.stderr
    assert not run.exists()  # refused before anything was written


def test_every_key_of_the_schemas_and_their_free_mappings_is_known():
    from cskill.cli import unknown_key
    from cskill.config import BaselineConfig, StudyConfig, TrainConfig

    for key in ("evolution.population", "domain.env_kwargs.rules", "domain.parameters.flap.train", "log.print_every"):
        assert unknown_key(key, TrainConfig) is None, key
    assert unknown_key("algo.learning_rate", BaselineConfig) is None
    assert unknown_key("grid_steps", StudyConfig) is None
    assert "did you mean log.print_every" in unknown_key("log.print_evry", TrainConfig)
    assert "not a block" in unknown_key("seed.x", TrainConfig)
    assert unknown_key("domain.stop.0.value", TrainConfig) is None  # a list's item, by its index
    assert "did you mean domain.stop.0.value" in unknown_key("domain.stop.0.valeu", TrainConfig)
