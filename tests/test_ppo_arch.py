"""``algo=ppo_arch``: evolution's Context/Skill/Controller as a PPO actor, played by SB3's loop and as a genome."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("sb3_contrib")

from cskill.baseline import agents  # noqa: E402
from cskill.baseline.agent_file import AgentSpec, read_agent  # noqa: E402
from cskill.baseline.arch_policy import actor_genome  # noqa: E402
from cskill.baseline.trainer import BaselineTrainer  # noqa: E402
from cskill.config import ConfigError, load_algo, load_domain, plain  # noqa: E402
from cskill.domain import Domain, TaskSet  # noqa: E402
from cskill.evaluation import Genomes  # noqa: E402
from cskill.evaluation.engine import rollout  # noqa: E402
from cskill.networks import ContextSkillNet, count_params, genome_to_module, layout  # noqa: E402
from tests.test_baseline import _cfg, _noisy_model, _sb3_reference, assert_same_episodes  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _tasks(domain: Domain, n_tasks: int, n_episodes: int) -> TaskSet:
    tasks = domain.training_tasks(np.random.default_rng(11))
    return TaskSet(tasks.names, tasks.params[:n_tasks, :n_episodes], tasks.seeds[:n_tasks, :n_episodes])


@pytest.mark.parametrize(
    "domain_name,arch,algo_name",
    [(d, a, k) for k in ("rppo_arch", "ppo_arch") for d in ("fb", "ll") for a in ("cs", "c", "s")],
)
def test_the_trained_actor_is_the_evolved_network_and_plays_as_sb3_does(domain_name, arch, algo_name):
    """SB3's own loop (predict with RecurrentPPO's state and episode_start, on single envs), the engine's agent
    player, and the evolved engine playing the actor's genome: the same episodes, to the last step (for
    rppo_arch's ``s`` too: memoryless inside RecurrentPPO, its actor LSTM running beside it unread)."""
    domain = Domain(load_domain(domain_name))
    algo = load_algo(algo_name, arch=arch)
    model = _noisy_model(domain, algo, seed=5, scale=1.0)
    genome = actor_genome(model.policy, arch)
    assert genome.shape == (count_params(arch, domain.n_obs, domain.n_act),)
    tasks = _tasks(domain, 2, 2)  # memory kept across a task's episodes, zeroed at the second task's start
    ref = _sb3_reference(domain, algo, model.policy, tasks)
    agent = rollout(domain, AgentSpec("x", plain(algo), model.policy.state_dict()), tasks)
    evolved = rollout(domain, Genomes(arch, genome[None]), tasks)
    assert len(ref) == len(agent["f0"]) == len(evolved["f0"]) == 4
    for table in (agent, evolved):
        assert_same_episodes(table, ref, domain_name)
    assert len({(r["length"], r["return"]) for r in ref}) > 1  # the shaken actor does not play every episode alike


def test_rppo_arch_trains_every_architecture_by_one_algorithm_with_one_critic():
    """cs, c and s: the same algorithm class, rollout and minibatch settings, and a critic of the same code,
    configuration and shapes (its own LSTM of 10 on the observation, then the MLP) that holds no actor tensor;
    only the actor's tensors differ with the architecture."""
    domain = Domain(load_domain("fb"))
    models = {a: _noisy_model(domain, load_algo("rppo_arch", arch=a), seed=2, scale=0.5) for a in ("cs", "c", "s")}
    from sb3_contrib import RecurrentPPO

    assert all(type(m) is RecurrentPPO for m in models.values())
    hyper = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef", "clip_range", "n_envs")
    settings = {a: tuple(str(getattr(m, k)) for k in hyper if k != "clip_range") for a, m in models.items()}
    assert len(set(settings.values())) == 1

    def critic(model):
        sd = model.policy.state_dict()
        keys = [k for k in sd if k.startswith(("lstm_critic.", "mlp_extractor.critic.", "value_net."))]
        return {k: tuple(sd[k].shape) for k in keys}

    shapes = {a: critic(m) for a, m in models.items()}
    assert shapes["cs"] == shapes["c"] == shapes["s"]
    assert {k.split(".")[0] for k in shapes["cs"]} == {"lstm_critic", "mlp_extractor", "value_net"}
    assert shapes["cs"]["lstm_critic.weight_ih_l0"] == (40, domain.n_obs)  # 4 gates x 10, on the observation
    assert shapes["cs"]["mlp_extractor.critic.0.weight"] == (64, 10 + domain.n_obs)  # [critic's h_t, obs_t]
    for m in models.values():
        p = m.policy
        assert p.lstm_critic is not p.lstm_actor and not p.shared_lstm and p.enable_critic_lstm
        assert type(p.mlp_extractor.critic) is torch.nn.Sequential
        assert p.mlp_extractor.critic[0].in_features == 10 + domain.n_obs
    # the critic's value does not move when the actor's context weights do (it never reads them)
    m = models["cs"]
    obs = torch.randn(5, domain.n_obs)
    state = (torch.zeros(1, 5, 10), torch.zeros(1, 5, 10))
    starts = torch.ones(5)
    before = m.policy.predict_values(obs, state, starts)
    with torch.no_grad():
        for p in m.policy.lstm_actor.parameters():
            p.add_(1.0)
    torch.testing.assert_close(m.policy.predict_values(obs, state, starts), before)


@pytest.mark.parametrize("arch", ["cs", "c", "s", "s_large"])
@pytest.mark.parametrize("algo_name", ["rppo_arch", "ppo_arch"])
def test_the_genome_holds_the_actors_weights_in_the_documented_layout(arch, algo_name):
    domain = Domain(load_domain("ll"))
    model = _noisy_model(domain, load_algo(algo_name, arch=arch), seed=1, scale=0.5)
    genome = actor_genome(model.policy, arch)
    net = genome_to_module(genome, arch, domain.n_obs, domain.n_act)
    sd = model.policy.state_dict()
    for slot in layout(arch, domain.n_obs, domain.n_act):
        mod, name = slot.name.split(".", 1)
        source = (
            sd[f"lstm_actor.{name}_l0"] if mod == "context" else sd[f"mlp_extractor.{slot.name}"]
        )  # SB3's names for the same tensors
        np.testing.assert_array_equal(genome[slot.offset : slot.offset + slot.size], source.numpy().ravel())
        np.testing.assert_array_equal(net.get_parameter(slot.name).detach().numpy(), source.numpy())
    # the actor's output is the controller's tanh output of that network, step by step, memory included
    obs = torch.randn(7, domain.n_obs)
    net.reset_memory()
    want = torch.stack([net.act(o) for o in obs])
    ext = model.policy.mlp_extractor
    with torch.no_grad():
        if arch in ("cs", "c") or algo_name == "rppo_arch":  # rppo_arch's s: the LSTM's h_t is there, unread
            h, _ = model.policy.lstm_actor(obs[:, None, :])  # (seq, batch 1, 10)
            latent = torch.cat([h[:, 0], obs], -1)
        else:
            latent = obs
        got = ext.forward_actor(latent)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


def test_the_action_distribution_stands_on_the_controller_outputs():
    """FB: Discrete(4) over the bit pairs = two independent Bernoullis with logits k*y_i (bits lowest first, as
    MultiBinaryAsDiscrete); LL: logits k*y; driving: a Gaussian with mean y. Each mode is the evolved action."""
    y_fb = torch.tensor([[0.3, -0.6], [-0.2, 0.9]])
    fb = Domain(load_domain("fb"))
    policy = agents.new_model(
        fb, load_algo("ppo_arch", arch="s"), agents.make_vec_env(fb, load_algo("ppo_arch", arch="s"), 1, 0), 0
    ).policy
    with torch.no_grad():
        policy.action_net.log_scale.fill_(np.log(2.5))
        dist = policy.action_dist.proba_distribution(action_logits=policy.action_net(y_fb))
        p = dist.distribution.probs.numpy()
    sig = 1 / (1 + np.exp(-2.5 * y_fb.numpy()))
    for k in range(4):
        b0, b1 = k & 1, (k >> 1) & 1
        want = (sig[:, 0] if b0 else 1 - sig[:, 0]) * (sig[:, 1] if b1 else 1 - sig[:, 1])
        np.testing.assert_allclose(p[:, k], want, rtol=1e-5)
    mode = dist.mode().numpy()
    np.testing.assert_array_equal(np.stack([mode & 1, mode >> 1], 1).astype(bool), fb.map_actions(y_fb))

    ll = Domain(load_domain("ll"))
    policy = agents.new_model(
        ll, load_algo("ppo_arch", arch="s"), agents.make_vec_env(ll, load_algo("ppo_arch", arch="s"), 1, 0), 0
    ).policy
    y = torch.tensor([[0.1, 0.7, -0.3, 0.2]])
    with torch.no_grad():
        logits = policy.action_net(y)
    torch.testing.assert_close(logits, y * policy.action_net.log_scale.exp())
    assert int(logits.argmax()) == int(ll.map_actions(y)[0]) == 1

    drive = Domain(load_domain("drive"))
    algo = load_algo("ppo_arch", arch="s")
    policy = agents.new_model(drive, algo, agents.make_vec_env(drive, algo, 1, 0), 0).policy
    y = torch.tensor([[0.4, -0.8]])
    with torch.no_grad():
        dist = policy.action_dist.proba_distribution(policy.action_net(y), policy.log_std)
    torch.testing.assert_close(dist.mode(), y)
    assert "action_net.log_scale" not in policy.state_dict()  # a Gaussian has SB3's log_std, no scale


@pytest.mark.parametrize(("algo_name", "arch", "group"), [("ppo_arch", "c", "ppo-c"), ("rppo_arch", "s", "rppo-s")])
def test_an_arch_run_trains_resumes_and_its_agent_reads_back(tmp_path, algo_name, arch, group):
    cfg = _cfg(algo=algo_name)
    cfg.algo = load_algo(algo_name, arch=arch)
    cfg.algo.n_steps, cfg.algo.batch_size = 64, 32
    s = BaselineTrainer(cfg, tmp_path / arch).run()
    assert s.arch == group and s.algo == algo_name and s.timesteps == 256
    agent = read_agent(tmp_path / arch / "final" / "agent.pt")
    assert agent.arch == group and agent.algo["arch"] == arch
    genome = actor_genome(agents.rebuild_policy(Domain(agent.domain), cfg.algo, agent.state_dict), arch)
    fresh = ContextSkillNet(arch, 6, 2)
    assert genome.shape == (sum(p.numel() for p in fresh.parameters()),)
    more = BaselineTrainer(_with(cfg, total_timesteps=384), tmp_path / arch).run()
    assert more.timesteps == 384


def _with(cfg, **kw):
    for k, v in kw.items():
        setattr(cfg, k, v)
    return cfg


def test_arch_is_checked_with_its_algo(tmp_path):
    cfg = _cfg(algo="ppo_arch")
    cfg.algo.arch, cfg.algo.name = "cx", "ppo-cx"
    with pytest.raises(ConfigError, match="arch='cx': must be one of cs, c, s, s_large"):
        BaselineTrainer(cfg, tmp_path / "a")
    cfg = _cfg(algo="recurrent_ppo")
    cfg.arch = "c"
    with pytest.raises(ConfigError, match="arch=.c.: is for algo=rppo_arch"):
        BaselineTrainer(cfg, tmp_path / "b")
    with pytest.raises(ValueError, match="arch=c is for algo=rppo_arch or ppo_arch"):
        load_algo("recurrent_ppo", arch="c")


@pytest.mark.e2e
def test_the_command_line_names_the_run_by_its_architecture(tmp_path):
    """A real ``baseline.py`` run: ``algo=ppo_arch arch=s`` trains into runs/fb/ppo-s/seed0 (the study group
    ppo-s); a bad arch is one line naming the choices."""
    base = [sys.executable, str(ROOT / "baseline.py"), "+domain=fb", "algo=ppo_arch", "total_timesteps=256"]
    small = ["n_envs=2", "algo.n_steps=64", "algo.batch_size=32", "check_every=128", "validation_episodes=5"]
    out = subprocess.run(
        [*base, "arch=s", *small, f"hydra.run.dir={tmp_path}/runs/fb/ppo-s/seed0"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert read_agent(tmp_path / "runs/fb/ppo-s/seed0/final/agent.pt").arch == "ppo-s"
    default = subprocess.run(
        [*base, *small, "--cfg", "job", "--resolve"], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert "name: ppo-cs" in default.stdout and "arch: cs" in default.stdout  # arch defaults to cs
    bad = subprocess.run([*base, "arch=x", *small], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert bad.returncode != 0 and "arch='x': must be one of cs, c, s, s_large" in bad.stderr
    assert "Traceback" not in bad.stderr
