"""The gradient-RL baselines: training envs, the engine's agent player against SB3's own loop, runs, studies."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch

pytest.importorskip("sb3_contrib")

from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack  # noqa: E402

from cskill.baseline import agents  # noqa: E402
from cskill.baseline.agent_file import AgentFileError, AgentSpec, read_agent  # noqa: E402
from cskill.baseline.trainer import BaselineTrainer  # noqa: E402
from cskill.config import BaselineConfig, ConfigError, load_algo, load_domain, plain  # noqa: E402
from cskill.domain import Domain, TaskSet  # noqa: E402
from cskill.evaluation.engine import rollout  # noqa: E402
from envs.wrappers import Episode, GroupEpisodesByTask, MultiBinaryAsDiscrete, TaskAsEpisode  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _noisy_model(domain: Domain, algo, seed: int, scale: float):
    """A fresh model with its weights shaken, so that its deterministic actions depend on the observation."""
    model = agents.new_model(domain, algo, agents.make_vec_env(domain, algo, 2, seed), seed)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in model.policy.named_parameters():
            if name.endswith("bias"):
                p.zero_()  # no action wins by its bias alone
            else:
                p.add_(torch.randn(p.shape, generator=g) * scale)
    return model


def assert_same_episodes(table, ref: list[dict], domain_name: str) -> None:
    """The engine's table equals SB3's episodes (:func:`_sb3_reference`): lengths, and FB's hits and pipes or
    the return."""
    np.testing.assert_array_equal(table["length"], [r["length"] for r in ref])
    if domain_name == "fb":
        np.testing.assert_array_equal(table["f0"], [r["final_info"]["hits"] for r in ref])
        np.testing.assert_array_equal(table["f1"], [r["final_info"]["pipes"] for r in ref])
    else:
        np.testing.assert_allclose(table["f0"], [r["return"] for r in ref], rtol=1e-9, atol=1e-9)


def _sb3_reference(domain: Domain, algo, policy, tasks: TaskSet) -> list[dict]:
    """Each task through SB3's own machinery: a DummyVecEnv of one env playing the task as one episode, SB3's
    VecFrameStack, ``policy.predict`` with RecurrentPPO's state and episode_start. Per inner episode: its
    return, length and last info."""
    out = []
    E = tasks.seeds.shape[1]
    for t in range(tasks.n_tasks):
        eps = [Episode(dict(zip(tasks.names, tasks.params[t, e])), int(tasks.seeds[t, e])) for e in range(E)]
        eps.append(Episode({}, 0))  # what DummyVecEnv's own reset after the task's end plays

        def make(eps=eps):
            env = TaskAsEpisode(GroupEpisodesByTask(gymnasium.make(domain.env_id, **domain.cfg.env_kwargs), [eps]), E)
            return MultiBinaryAsDiscrete(env) if isinstance(env.action_space, gymnasium.spaces.MultiBinary) else env

        venv = DummyVecEnv([make])
        venv = VecFrameStack(venv, algo.n_stack) if algo.n_stack > 1 else venv
        obs, state, start = venv.reset(), None, np.ones(1, dtype=bool)
        while True:
            if agents.is_recurrent(algo):
                action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
            else:
                action, _ = policy.predict(obs, deterministic=True)
            start[:] = False
            obs, _, done, infos = venv.step(action)
            if done[0]:
                out += infos[0]["inner_episodes"]
                break
        venv.close()
    return out


@pytest.mark.parametrize(
    "domain_name,algo_name",
    [("fb", "ppo_stack"), ("fb", "recurrent_ppo"), ("ll", "recurrent_ppo"), ("ll", "ppo_stack")],
)
def test_engine_plays_an_agent_as_sb3_does(domain_name, algo_name):
    """The batched engine's agent player = SB3's frame stack / LSTM loop on single envs, episode for episode
    (the LSTM state carried across a task's episodes and zeroed at its start in both)."""
    domain, algo = Domain(load_domain(domain_name)), load_algo(algo_name)
    model = _noisy_model(domain, algo, seed=3, scale=1.0)
    tasks = domain.training_tasks(np.random.default_rng(7))
    tasks = TaskSet(tasks.names, tasks.params[:2, :3], tasks.seeds[:2, :3])  # 2 tasks x 3 episodes
    spec = AgentSpec("x", plain(algo), model.policy.state_dict())
    table = rollout(domain, spec, tasks)
    ref = _sb3_reference(domain, algo, model.policy, tasks)
    assert len(ref) == len(table["f0"]) == 6
    assert_same_episodes(table, ref, domain_name)
    assert len(set(table["f0"].tolist())) > 1  # the shaken policy does not play every episode alike


def test_training_envs_vary_one_parameter_per_task_with_a_fresh_value_per_episode(fb_domain):
    env = agents.make_env(fb_domain, seed=0)
    assert env.action_space == gymnasium.spaces.Discrete(4)
    seen = []
    env.reset(seed=1)
    for _ in range(3):  # three tasks of 5 episodes, each played as one outer episode
        done, params = False, []
        while not done:
            _, _, term, trunc, info = env.step(env.action_space.sample())
            done = term or trunc
        params = [ep["final_info"]["params"] for ep in info["inner_episodes"]]
        seen.append(params)
        env.reset()
    nominal = dict(zip(fb_domain.names, fb_domain.nominal()))
    for task in seen:
        assert len(task) == 5
        varied = {k for p in task for k, v in p.items() if v != nominal[k]}
        assert len(varied) == 1  # one parameter per task
        (name,) = varied
        values = [p[name] for p in task]
        lo, hi = fb_domain.cfg.parameters[name].train
        assert len(set(values)) == 5 and all(lo <= v <= hi for v in values)  # fresh per episode, in range


def _same(a, b, where: str = "", final_keys: set[str] = frozenset()) -> None:
    """a == b, exactly (arrays: values and dtype), through dicts, lists and tuples, except: Monitor's wall time
    ``t``; an inner episode's final info, which is the single env's info on one side and the batched env's info
    row on the other (their key sets differ), is compared on the keys both have, which must hold ``final_keys``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and np.array_equal(a, b), where
    elif isinstance(a, dict):
        if where.endswith("final_info"):
            keys = set(a) & set(b)
            assert final_keys <= keys, f"{where} lacks {sorted(final_keys - keys)}"
        else:
            keys = (set(a) | set(b)) - {"t"}
        for k in keys:
            assert k in a and k in b, f"{where}.{k} is only in one"
            _same(a[k], b[k], f"{where}.{k}", final_keys)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]", final_keys)
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.parametrize(("domain_name", "steps"), [("fb", 1050), ("ll", 700), ("drive", 650)])
def test_the_batched_training_env_plays_what_dummy_vec_env_plays(domain_name, steps):
    """The fast path (the domain's batched env) against SB3's DummyVecEnv over the single wrapped envs: the same
    observations, rewards, ends, terminal observations and task records, step for step, with random actions."""
    cfg = load_domain(domain_name)
    cfg.episodes_per_task = min(cfg.episodes_per_task, 2)  # FB: an agent episode (a task) ends within 1050 steps
    domain, algo = Domain(cfg), load_algo("ppo_arch")
    runs = []
    for batched in (False, True):
        venv = agents.make_vec_env(domain, algo, 2, 3, start=5, batched=batched)
        venv.seed(11)  # as SB3's model does
        rng = np.random.default_rng(0)
        steps_seen = [venv.reset()]
        for _ in range(steps):
            if isinstance(venv.action_space, gymnasium.spaces.Discrete):
                action = rng.integers(0, venv.action_space.n, size=2)
            else:
                action = rng.uniform(-1, 1, size=(2, *venv.action_space.shape)).astype(np.float32)
            obs, reward, done, infos = venv.step(action)
            keys = ("TimeLimit.truncated", "terminal_observation", "inner_episodes", "episode")
            kept = [{k: i[k] for k in keys if k in i} for i in infos]
            steps_seen.append((obs, reward, done, kept))
        venv.close()
        runs.append(steps_seen)
    ref, fast = runs
    sources = [o.source for o in domain.objectives] + [m.source for m in domain.cfg.metrics]
    _same(ref, fast, domain_name, {s[5:] for s in sources if s.startswith("info:")})
    ends = [i for _, _, done, infos in ref[1:] for i, d in zip(infos, done) if d]
    assert ends, "no agent episode ended: the comparison saw no task's end"
    assert all(len(i["inner_episodes"]) == domain.cfg.episodes_per_task or domain_name != "fb" for i in ends)
    if domain_name == "fb":  # truncated at 500 steps: SB3 bootstraps from the terminal observation
        assert all(i["TimeLimit.truncated"] and i["terminal_observation"].dtype == np.float32 for i in ends)


def test_ppo_trained_on_the_batched_env_is_ppo_trained_on_dummy_vec_env():
    """The same seed gives the same trained weights on either env (RecurrentPPO, across an agent episode's end)."""
    cfg = load_domain("fb")
    cfg.episodes_per_task = 2
    domain, algo = Domain(cfg), load_algo("ppo_arch", arch="cs")
    algo.n_steps, algo.batch_size = 350, 175
    weights = []
    for batched in (False, True):
        model = agents.new_model(domain, algo, agents.make_vec_env(domain, algo, 2, 4, batched=batched), 4)
        model.learn(2100)  # 3 rollouts of 2 x 350 steps: each env ends two inner episodes and one task
        weights.append(model.policy.state_dict())
        model.get_env().close()
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    fresh = agents.new_model(domain, algo, agents.make_vec_env(domain, algo, 2, 4), 4).policy.state_dict()
    assert not all(torch.equal(fresh[k], weights[0][k]) for k in fresh)  # it trained


def _cfg(domain: str = "fb", algo: str = "ppo_stack", **kw) -> BaselineConfig:
    algo_cfg = load_algo(algo)
    algo_cfg.n_steps, algo_cfg.batch_size = 64, 32
    cfg = BaselineConfig(
        domain=load_domain(domain),
        algo=algo_cfg,
        n_envs=2,
        total_timesteps=256,
        check_every=128,
        checkpoint_every=128,
        validation_episodes=20,
        progress=False,
    )
    for k, v in kw.items():
        setattr(cfg, k, v)
    return cfg


def test_a_tiny_run_trains_is_deterministic_and_resumes(tmp_path):
    a = BaselineTrainer(_cfg(), tmp_path / "a").run()
    b = BaselineTrainer(_cfg(), tmp_path / "b").run()
    wa, wb = (read_agent(tmp_path / r / "final" / "agent.pt").state_dict for r in ("a", "b"))
    assert all(torch.equal(wa[k], wb[k]) for k in wa)  # same seed, same agent
    assert a.validation == b.validation and a.timesteps == 256
    assert a.env_steps == 256 and a.eval_env_steps > 0 and not a.rule_met
    fresh = agents.new_model(
        Domain(load_domain("fb")), _cfg().algo, agents.make_vec_env(Domain(load_domain("fb")), _cfg().algo, 2, 0), 0
    ).policy.state_dict()
    assert not all(torch.equal(wa[k], fresh[k]) for k in wa)  # it learned something (weights moved)
    state = json.loads((tmp_path / "a" / "checkpoint" / "state.json").read_text())
    assert state["timesteps"] == 256 and len(state["checks"]) == 2
    models = sorted(p.name for p in (tmp_path / "a" / "checkpoint").glob("model_*.zip"))
    assert models == [state["model"]] == ["model_256.zip"]  # the state names its model; older ones are gone
    more = BaselineTrainer(_cfg(total_timesteps=384), tmp_path / "a").run()  # resume for one more round
    assert (
        more.timesteps == 384
        and len(json.loads((tmp_path / "a" / "checkpoint" / "state.json").read_text())["checks"]) == 3
    )
    lines = (tmp_path / "a" / "final" / "curve.csv").read_text().splitlines()
    assert lines[0].startswith("timesteps,") and len(lines) == 4
    assert list((tmp_path / "a" / "tb").glob("events.out.tfevents.*"))
    with pytest.raises(Exception, match="other settings"):  # a changed learning setting is refused
        BaselineTrainer(_cfg(seed=5, total_timesteps=512), tmp_path / "a").run()


def test_a_resumed_baseline_reads_only_tensors_from_sb3s_zip(tmp_path):
    """SB3's zip holds its attributes as JSON with cloudpickled entries; a tampered one (a valid zip, a payload
    that writes a file when unpickled) resumes from its tensors and runs nothing."""
    import base64
    import pickle
    import zipfile

    BaselineTrainer(_cfg(), tmp_path / "a").run()
    state = json.loads((tmp_path / "a" / "checkpoint" / "state.json").read_text())
    model = tmp_path / "a" / "checkpoint" / state["model"]
    marker = tmp_path / "ran.txt"
    payload = base64.b64encode(pickle.dumps(_WritesAFile(marker))).decode()
    with zipfile.ZipFile(model) as z:
        members = {n: z.read(n) for n in z.namelist()}
    data = json.loads(members["data"])
    data["lr_schedule"] = {":type:": "<class 'function'>", ":serialized:": payload}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    pickle.loads(base64.b64decode(payload))  # the payload does run when unpickled...
    assert marker.exists()
    marker.unlink()
    more = BaselineTrainer(_cfg(total_timesteps=384), tmp_path / "a").run()  # ...but not on resume
    assert more.timesteps == 384 and not marker.exists()


class _WritesAFile:
    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.write_text, (Path(self.path), "ran"))


def test_a_met_rule_stops_the_run(tmp_path):
    d = load_domain("fb")
    d.stop[0].value, d.stop[1].value = 1e9, 0  # any agent meets this rule
    cfg = _cfg(total_timesteps=10_000)
    cfg.domain = d
    s = BaselineTrainer(cfg, tmp_path / "r").run()
    assert s.rule_met and s.rule_met_at == 128 and s.timesteps == 128 and s.stopped_by_rule


def test_bad_settings_and_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="n_stack"):
        BaselineTrainer(_stacked_rppo(), tmp_path / "x")
    with pytest.raises(ConfigError, match="episode_variants"):
        BaselineTrainer(_cfg(domain="drive"), tmp_path / "y")
    with pytest.raises(ConfigError, match="batch_size"):
        cfg = _cfg()
        cfg.algo.batch_size = 10_000
        BaselineTrainer(cfg, tmp_path / "z")
    cfg = _cfg()
    cfg.domain.baseline = {"gama": 0.9}
    with pytest.raises(ConfigError, match="domain.baseline: unknown key"):
        BaselineTrainer(cfg, tmp_path / "w")
    cfg.domain.baseline = {"gamma": 0.9}
    assert BaselineTrainer(cfg, tmp_path / "w").algo.gamma == 0.9  # the domain's own setting wins
    bad = tmp_path / "agent.pt"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(AgentFileError, match="not a cskill agent file"):
        read_agent(bad)
    torch.save({"format": "cskill-agent/1", "algo": {}, "domain": {}}, bad)
    with pytest.raises(AgentFileError, match="not a readable cskill agent"):
        read_agent(bad)


def _stacked_rppo() -> BaselineConfig:
    cfg = _cfg(algo="recurrent_ppo")
    cfg.algo.n_stack = 4
    return cfg


def test_a_baseline_enters_a_study_next_to_an_evolved_run_on_identical_episodes(tmp_path):
    """A tiny evolved run and a tiny baseline run in one study: the same episodes, their own groups."""
    from cskill.config import EvolutionConfig, LogConfig, StudyConfig, TrainConfig
    from cskill.evaluation import LocalEvaluator
    from cskill.study import pipeline
    from cskill.study.grid import study_tasks
    from cskill.study.runs import load_networks
    from cskill.trainer import Trainer

    BaselineTrainer(_cfg(algo="recurrent_ppo"), tmp_path / "rppo").run()
    Trainer(
        TrainConfig(
            domain=load_domain("fb"),
            evolution=EvolutionConfig(population=8, generations=1),
            workers=1,
            validation_episodes=20,
            log=LogConfig(progress=False),
        ),
        tmp_path / "cs",
    ).run()
    nets = load_networks([tmp_path / "cs", tmp_path / "rppo"], include_unfinished=True)
    assert [n.arch for n in nets] == ["cs", "recurrent_ppo"]
    domain = Domain(nets[0].domain)
    cfg = StudyConfig(
        runs=[],
        out=str(tmp_path / "study"),
        grid_steps=2,
        episodes=1,
        bootstrap=200,
        references=False,
        animate=False,
        progress=False,
        episode_cache=str(tmp_path / "episodes"),
    )
    tasks = study_tasks(domain, cfg.seed, cfg.grid_steps, cfg.episodes)
    st = pipeline.run(nets, domain, tasks, LocalEvaluator(domain), tmp_path / "study", cfg)
    table = np.load(tmp_path / "study" / "episodes.npz")
    a, b = (table["network"] == i for i in (0, 1))
    for col in ("seed", "task", "episode", *domain.names):
        np.testing.assert_array_equal(table[col][a], table[col][b])  # identical episodes
    assert a.sum() == tasks.n_episodes == 16
    assert set(st["groups"]) == {"cs-unfinished", "recurrent_ppo"}  # a baseline is finished at its budget
    report = (tmp_path / "study" / "report.md").read_text()
    assert "| recurrent_ppo/seed0 | recurrent_ppo | not met |" in report
    # its training cost counts its SB3 steps and its rule checks' episodes (curve.csv lists the checks), not its
    # validation's
    checks = np.genfromtxt(tmp_path / "rppo" / "final" / "curve.csv", delimiter=",", names=True, ndmin=1)
    steps = nets[1].summary.timesteps + int(checks["env_steps"].sum())
    assert checks.size >= 1 and nets[1].summary.validation["env_steps"] > 0
    assert f"| {steps:,} |" in report.split("| recurrent_ppo/seed0 |")[1].splitlines()[0]
    # the agent's test scores are what the engine gives when it plays the agent alone
    alone = rollout(domain, nets[1].spec(), tasks)
    np.testing.assert_array_equal(table["f0"][b], alone["f0"])
    # the agent's episodes are kept like a network's: a second study reads both back, plays nothing
    assert len(list((tmp_path / "episodes").glob("fb_*.npz"))) == 2

    class Refusing(LocalEvaluator):
        def evaluate(self, *args, **kwargs):
            raise AssertionError("played again although cached")

    again = pipeline.run(nets, domain, tasks, Refusing(domain), tmp_path / "again", cfg)
    assert json.dumps(again["groups"]) == json.dumps(st["groups"])  # (NaN-safe)


@pytest.mark.e2e
def test_hydra_command_line_runs_and_resumes(tmp_path):
    run = tmp_path / "run"
    base = [
        sys.executable,
        "baseline.py",
        "+domain=fb",
        "algo=ppo_stack",
        "n_envs=2",
        "algo.n_steps=64",
        "algo.batch_size=32",
        "check_every=128",
        "checkpoint_every=128",
        "validation_episodes=20",
        f"hydra.run.dir={run}",
    ]
    first = subprocess.run(base + ["total_timesteps=128"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "new run" in first.stdout and (run / "final" / "agent.pt").exists()
    second = subprocess.run(base + ["total_timesteps=256"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert "resuming at env step 128" in second.stdout
    assert json.loads((run / "final" / "summary.json").read_text())["timesteps"] == 256
    bad = subprocess.run(
        [sys.executable, "baseline.py", "+domain=fb", "n_envs=0", f"hydra.run.dir={tmp_path / 'b'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode != 0 and "n_envs=0" in bad.stderr and not (tmp_path / "b").exists()


@pytest.mark.parametrize("name", ["fb", "ll", "cartpole", "pendulum"])
def test_the_agents_spaces_are_the_training_envs_without_building_one(name):
    """spaces_of reads the domain's spaces; they equal those of the training env SB3 sees (frame-stacked or not)."""
    domain = Domain(load_domain(name))
    for algo_name in ("ppo_stack", "recurrent_ppo"):
        algo = load_algo(algo_name)
        venv = DummyVecEnv([lambda: agents.make_env(domain)])
        venv = VecFrameStack(venv, algo.n_stack) if algo.n_stack > 1 else venv
        try:
            obs, act = agents.spaces_of(domain, algo)
            assert obs == venv.observation_space and obs.dtype == venv.observation_space.dtype, (name, algo_name)
            assert act == venv.action_space, (name, algo_name)
        finally:
            venv.close()
