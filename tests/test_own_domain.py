"""A user's own domain: a YAML file plus a Gymnasium env, found from a path on the command line or an installed
package's entry point; what it may not be is refused before training, in one line naming the file and the key."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.envs.registration import register

import envs  # noqa: F401
from cskill.config import DOMAIN_FILES_ENV, ConfigError, DomainConfig, MetricConfig, domain_file, load_domain, typed
from cskill.domain import Domain
from cskill.evaluation import Genomes
from cskill.summary import RunSummary
from envs.classic import CartPoleVectorEnv

ROOT = Path(__file__).resolve().parents[1]
ACROBOT = """\
defaults:
  - /domain_schema@_here_
  - _self_

name: {name}
env_id: Acrobot-v1
parameters:
  LINK_MASS_1:   {{train: [0.8, 1.2], general: [0.25, 1.75], grid_steps: 2, bounds: [0.01, 100.0]}}
  LINK_LENGTH_1: {{train: [0.8, 1.2], general: [0.25, 1.75], grid_steps: 2, bounds: [0.01, 100.0]}}
objectives:
  - {{name: joint_speed, source: "mean_abs:obs[5]", sense: min, hv_ref: 30.0}}
  - {{name: swing_time,  source: length,            sense: min, hv_ref: 500.0}}
episodes_per_task: 1
stop:
  - {{objective: swing_time, op: "<=", value: 100.0}}
safety:
  - {{objective: swing_time, op: "<=", value: 100.0}}
"""


def write_domain(tmp_path, name="acro", text=ACROBOT, **replace) -> Path:
    body = text.format(name=name)
    for old, new in replace.items():
        body = body.replace(old, new)
    path = tmp_path / f"{name}.yaml"
    path.write_text(body)
    return path


def run(script, *args, env=None, cwd=None):
    return subprocess.run(
        [sys.executable, str(ROOT / script), *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600
    )


def user_domain(tmp_path, name="acro", **replace) -> Domain:
    """The domain of a file, as the command line would read it."""
    import yaml

    data = yaml.safe_load(write_domain(tmp_path, name, **replace).read_text())
    data.pop("defaults")
    return Domain(typed(DomainConfig, data))


PAGE = ROOT / "docs" / "your-own-domain.md"


@pytest.mark.docs_run
def test_the_tutorial_runs_as_written(tmp_path):
    """Gymnasium's Acrobot, which the package does not ship: the page's file and commands, as they are written."""
    import json
    import re

    text = PAGE.read_text()
    (tmp_path / "acrobot.yaml").write_text(re.findall(r"```yaml\n(.*?)```", text, flags=re.S)[0])
    commands = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert [c.split()[0] for c in commands] == ["cskill-train", "cskill-study"]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for command in commands:
        out = subprocess.run(
            ["bash", "-c", command], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600
        )
        assert out.returncode == 0, (command, out.stderr[-2000:])
    summary = RunSummary.read(tmp_path / "runs/acrobot/cs/final/summary.json")
    assert summary.domain == "acrobot" and set(summary.final) == {"joint_speed", "swing_time"}
    assert 0 < summary.final["swing_time"] <= 500 and summary.final["joint_speed"] > 0
    stats = json.loads((tmp_path / "runs/acrobot/study/stats.json").read_text())
    assert stats["domain"] == "acrobot" and (tmp_path / "runs/acrobot/study/report.md").exists()
    # the run names its domain, never its file: without the file on the command line it is not installed
    refused = run("generalize.py", "runs=[runs/acrobot/cs]", "out=s0", cwd=tmp_path)
    assert refused.returncode != 0 and "domain.name='acrobot' is not one of" in refused.stderr
    assert "+domain=path/to/NAME.yaml" in refused.stderr


def test_an_installed_packages_entry_point_adds_a_domain(tmp_path):
    pkg = tmp_path / "mydomains"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    write_domain(pkg, "acrobot_ep")
    dist = tmp_path / "mydomains-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mydomains\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[cskill.domains]\nacrobot_ep = mydomains:acrobot_ep.yaml\n")
    code = (
        "from cskill.config import available, load_domain; from cskill.domain import Domain; "
        "d = Domain(load_domain('acrobot_ep')); print('acrobot_ep' in available('domain'), d.names, d.step_stats)"
    )
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-1500:]
    assert out.stdout.split() == ["True", "('LINK_MASS_1',", "'LINK_LENGTH_1')", "('mean_abs:obs[5]',)"]
    listing = subprocess.run(
        [sys.executable, str(ROOT / "train.py")], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert "acrobot_ep" in listing.stderr  # the domains a user may pick


def test_a_domain_file_that_cannot_be_is_refused_in_one_line_naming_file_and_key(tmp_path, monkeypatch):
    cases = [
        ({"LINK_MASS_1:": "LINK_MAS_1:"}, "domain.parameters.LINK_MAS_1.bounds", "has no attribute 'LINK_MAS_1'"),
        (
            {"LINK_MASS_1:   {train: [0.8, 1.2], general: [0.25,": "LINK_MASS_1: {train: [0.8, 1.2], general: [1e-3,"},
            "domain.parameters.LINK_MASS_1",
            "physical low 0.01 <= general low",
        ),
        (
            {"mean_abs:obs[5]": "mean_abs:obs[9]"},
            "domain.objectives[0].source: step statistic 'mean_abs:obs[9]'",
            "obs has 6 entries",
        ),
        ({"source: length": "source: info:swing"}, "domain.objectives[1].source 'info:swing'", "info has no 'swing'"),
        (
            {", bounds: [0.01, 100.0]}\n  LINK_LENGTH_1": "}\n  LINK_LENGTH_1"},
            "domain.parameters.LINK_MASS_1.bounds",
            "missing",
        ),
    ]
    for i, (replace, key, why) in enumerate(cases):  # as the command line reads the file, in this process
        path = write_domain(tmp_path, f"bad{i}", **replace)
        monkeypatch.setenv(DOMAIN_FILES_ENV, "")
        with pytest.raises(ConfigError) as err:
            Domain(load_domain(domain_file(str(path)))).check_env()
        message = str(err.value)
        assert "\n" not in message and str(path) in message and key in message and why in message, message
    for text, why in [("name: other\n", "key 'name' must be the file's name"), ("- a list\n", "YAML mapping")]:
        path = tmp_path / "odd.yaml"
        path.write_text(text)
        with pytest.raises(ConfigError, match=why):
            domain_file(str(path))
    with pytest.raises(ConfigError, match="built-in domain's name"):
        domain_file(str(write_domain(tmp_path, "fb")))
    # and through the command, once: one line, nothing written
    path = write_domain(tmp_path, "bad_cli", **cases[0][0])
    out = run("train.py", f"+domain={path}", f"hydra.run.dir={tmp_path / 'r'}", cwd=tmp_path)
    lines = out.stderr.strip().splitlines()
    assert out.returncode != 0 and len(lines) == 1 and str(path) in lines[0] and cases[0][1] in lines[0], lines
    assert not (tmp_path / "r").exists()


class _WrongGravity(CartPoleVectorEnv):
    """A batched CartPole whose gravity points up: it disagrees with its single env from the first step."""

    def _physics(self, a, move):
        self.p["gravity"] = -np.abs(self.p["gravity"])
        return super()._physics(a, move)


def test_a_batched_env_that_disagrees_with_its_single_env_is_refused():
    if "test/WrongCartPole-v0" not in gymnasium.registry:
        register(
            id="test/WrongCartPole-v0",
            entry_point="envs.classic:cartpole",
            vector_entry_point=f"{__name__}:_WrongGravity",
            max_episode_steps=500,
            disable_env_checker=True,
        )
    wrong = Domain(dataclasses.replace(load_domain("cartpole"), env_id="test/WrongCartPole-v0"))
    with pytest.raises(
        ConfigError,
        match=r"conf/domain/cartpole.yaml: domain.env_id 'test/WrongCartPole-v0'.*"
        r"disagrees with its single env on the first step \(step observation",
    ):
        wrong.check_env()
    Domain(load_domain("cartpole")).check_env()  # the real one agrees


def test_step_statistics_are_the_episodes_means_of_what_the_env_showed(tmp_path):
    """mean_abs:obs[0] over CartPole's float32 observations against the env's own info abs_x (its float64 state)."""
    from cskill.evaluation import rollout

    cfg = load_domain("cartpole")
    objectives = [dataclasses.replace(cfg.objectives[0], source="mean_abs:obs[0]"), cfg.objectives[1]]
    metrics = [*cfg.metrics, MetricConfig(name="abs_x_info", source="info:abs_x")]
    domain = Domain(dataclasses.replace(cfg, objectives=objectives, metrics=metrics))
    tasks = domain.training_tasks(np.random.default_rng(1))
    genomes = np.random.default_rng(2).normal(0, 1, (3, _n_params(domain)))
    table = rollout(domain, Genomes("cs", genomes), tasks)
    np.testing.assert_allclose(table["f0"], table["abs_x_info"], rtol=1e-6, atol=1e-7)
    assert (table["f0"] > 0).all()


def _n_params(domain):
    from cskill.networks import count_params

    return count_params("cs", domain.n_obs, domain.n_act)


def test_a_parameter_named_as_a_table_column_is_refused(tmp_path):
    """CartPole's own attribute ``length`` (CARL's name) would overwrite the tables' episode lengths."""
    bad = write_domain(tmp_path, "col", **{"LINK_LENGTH_1:": "length:"})
    out = run("train.py", f"+domain={bad}", cwd=tmp_path)
    assert out.returncode != 0 and "domain.parameters.length: 'length' names a column" in out.stderr
    line = "LINK_LENGTH_1: {train: [0.8, 1.2], general: [0.25, 1.75], grid_steps: 2, bounds: [0.01, 100.0]}"
    arm = line.replace("LINK_LENGTH_1:", "arm:").replace("100.0]}", "100.0], attribute: LINK_LENGTH_1}")
    good = user_domain(tmp_path, "col2", **{line: arm})
    assert good.names == ("LINK_MASS_1", "arm") and good.specs["arm"].nominal == 1.0
    env = good.make_env()
    env.reset(seed=0, options={"params": {"arm": 1.5}})
    assert env.unwrapped.LINK_LENGTH_1 == 1.5


def test_a_box_action_space_gets_tanh_mapped_onto_its_bounds():
    pendulum = Domain(load_domain("pendulum"))
    out = np.array([[-1.0], [-0.5], [0.0], [1.0]], dtype=np.float32)
    np.testing.assert_array_equal(pendulum.map_actions(out), [[-2.0], [-1.0], [0.0], [2.0]])
    llc = Domain(load_domain("llc"))  # a Box of [-1, 1]: the outputs themselves, bit for bit
    x = np.random.default_rng(0).uniform(-1, 1, (5, 2)).astype(np.float32)
    np.testing.assert_array_equal(llc.map_actions(x), x)


def test_a_received_file_cannot_change_which_attribute_a_parameter_sets(tmp_path):
    """A network file's domain is data: a parameter's attribute or bounds that differ from the installed domain's
    (which decide what is set on the env) are refused, as its env id is."""
    from cskill.trust import trusted_domain

    installed = load_domain("cartpole")
    pole = dataclasses.replace(installed.parameters["pole_length"], attribute="x_threshold", bounds=[0.0, 9.0])
    embedded = dataclasses.replace(installed, parameters={**installed.parameters, "pole_length": pole})
    with pytest.raises(ValueError, match=r"domain.parameters.pole_length.bounds: file \[0.0, 9.0\] vs installed None"):
        trusted_domain(embedded, source="net.pt")
    with pytest.raises(ValueError, match="domain.parameters.pole_length.attribute: file 'x_threshold'"):
        trusted_domain(embedded, installed, source="net.pt")
    assert trusted_domain(installed, source="net.pt").parameters == installed.parameters
