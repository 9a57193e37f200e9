"""Run directories, networks, caches and summaries from someone else are data: a string read from one never becomes
a path outside its directory, a module to import or a place to write; no writer follows a symlink; a cache entry
is verified before use; every number is checked before it sizes anything. Each attack file is built here, small."""

from __future__ import annotations

import io
import json
import os
import resource
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from cskill import checkpoint
from cskill.checkpoint import CheckpointError
from cskill.config import CONF_DIR, ConfigError, TrainConfig, load_domain, plain
from cskill.domain import Domain
from cskill.network_file import NetworkFileError, read_network, save_network
from cskill.networks import count_params
from cskill.trust import SymlinkInRunDir
from tests.helpers import run_summary

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))


def _network(path: Path, domain=None, arch: str = "s", seed: int = 0) -> Path:
    domain = domain or load_domain("fb")
    path.parent.mkdir(parents=True, exist_ok=True)
    genome = np.linspace(-1, 1, count_params(arch, 6, 2)).astype(np.float32)
    save_network(path, genome, arch, 6, 2, domain, seed, 1, {"hits": 0.0, "pipes": 1.0})
    return path


def _summary(run: Path, **fields) -> Path:
    s = {**run_summary("s", 0, rule_met_at=0).to_dict(), **fields}
    path = run / "final" / "summary.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(s))
    return path


def _edit_network(path: Path, edit) -> None:
    blob = torch.load(path, weights_only=True)
    edit(blob)
    torch.save(blob, path)


# ------------------------------------------------------------------ 1. names from files that become paths
def test_a_domain_name_in_a_network_file_is_never_a_path(tmp_path):
    """A name such as ``../../x/config_domain`` (relative to the installed conf/domain) or an absolute path would
    make a YAML shipped beside the network count as an installed domain, with references it imports."""
    shipped = tmp_path / "received" / "config_domain.yaml"
    shipped.parent.mkdir()
    shipped.write_text((CONF_DIR / "domain" / "fb.yaml").read_text())
    relative = os.path.relpath(shipped.with_suffix(""), CONF_DIR / "domain")
    for name in (relative, str(shipped.with_suffix(""))):
        d = load_domain("fb")
        d.name = name
        net = _network(tmp_path / "run" / "final" / "network.pt", d)
        with pytest.raises(NetworkFileError, match=r"network.pt: domain.name=.* is not one of .*fb"):
            read_network(net)
        with pytest.raises(ValueError, match="unknown domain"):
            load_domain(name)


def test_a_baseline_checkpoint_names_only_its_own_model(tmp_path):
    pytest.importorskip("sb3_contrib")
    from cskill.baseline.trainer import BaselineTrainer
    from tests.test_baseline import _cfg

    other = tmp_path / "other_run" / "checkpoint" / "model_256.zip"
    other.parent.mkdir(parents=True)
    other.write_bytes(b"someone else's model")
    run = tmp_path / "run"
    (run / "checkpoint").mkdir(parents=True)
    state = {"config": plain(_cfg()), "timesteps": 256, "model": "../../other_run/checkpoint/model_256.zip"}
    (run / "checkpoint" / "state.json").write_text(json.dumps(state))
    with pytest.raises(CheckpointError, match=r"state.json: model='\.\./\.\./other_run.* is not a checkpoint of this"):
        BaselineTrainer(_cfg(), run).run()
    assert other.read_bytes() == b"someone else's model"  # neither resumed from nor deleted


def test_collect_results_builds_no_path_from_a_summarys_arch(tmp_path):
    import collect_results

    campaign, out = tmp_path / "campaign", tmp_path / "results" / "fb"
    run = campaign / "fb_s_seed0"
    _network(run / "final" / "network.pt")
    (run / "config.yaml").write_text("seed: 0\n")
    (run / "final" / "curve.csv").write_text("generation\n1\n")
    _summary(run, arch="../../escaped", wall_time_s=1.0, generations=1)
    with pytest.raises(ValueError, match=r"summary.json: arch='\.\./\.\./escaped' is not one of cs, c, s"):
        collect_results.collect(campaign, out)
    assert not (tmp_path / "escaped_seed0").exists() and not out.exists()
    _summary(run, seed="0/../../x", wall_time_s=1.0, generations=1)
    with pytest.raises(ValueError, match=r'summary.json: seed="0/\.\./\.\./x" must be int'):
        collect_results.collect(campaign, out)


def test_an_agent_files_group_name_is_one_of_the_known_groups(tmp_path):
    pytest.importorskip("sb3_contrib")
    from cskill.baseline.agent_file import AgentFileError, read_agent
    from cskill.trust import run_groups

    assert {"cs", "c", "s", "ppo_stack", "recurrent_ppo", "rppo-cs", "ppo-s"} <= set(run_groups())
    from cskill.baseline.trainer import BaselineTrainer
    from tests.test_baseline import _cfg

    BaselineTrainer(_cfg(total_timesteps=128), tmp_path / "a").run()
    path = tmp_path / "a" / "final" / "agent.pt"
    blob = torch.load(path, weights_only=True)
    blob["algo"]["name"] = "../../cache_escape"
    torch.save(blob, path)
    with pytest.raises(AgentFileError, match=r"agent.pt: algo.name='\.\./\.\./cache_escape' is not one of"):
        read_agent(path)


# ------------------------------------------------------------------ 2. symlinks in a received run directory
@pytest.mark.parametrize("link", ["config.yaml", ".lock", "final"])
def test_a_run_directory_with_a_symlink_is_refused_before_anything_is_written(tmp_path, link):
    from cskill.trainer import Trainer

    target = tmp_path / "private"
    target.mkdir() if link == "final" else target.write_text("precious\n")
    run = tmp_path / "run"
    run.mkdir()
    (run / link).symlink_to(target)
    cfg = TrainConfig(domain=load_domain("fb"), workers=1)
    cfg.evolution.population, cfg.evolution.generations = 8, 1
    with pytest.raises(SymlinkInRunDir, match=rf"{link} is a symlink inside the run directory"):
        Trainer(cfg, run).run()
    if link == "final":
        assert list(target.iterdir()) == []
    else:
        assert target.read_text() == "precious\n"
    assert sorted(p.name for p in run.iterdir()) == [link]


def test_collect_results_copies_nothing_through_a_symlink(tmp_path):
    import collect_results

    secret = tmp_path / "secret.yaml"
    secret.write_text("token: 123\n")
    run = tmp_path / "campaign" / "fb_s_seed0"
    _network(run / "final" / "network.pt")
    (run / "final" / "curve.csv").write_text("generation\n1\n")
    _summary(run, wall_time_s=1.0, generations=1)
    (run / "config.yaml").symlink_to(secret)
    out = tmp_path / "results" / "fb"
    with pytest.raises(SymlinkInRunDir, match="config.yaml is a symlink"):
        collect_results.collect(tmp_path / "campaign", out)
    assert not list(tmp_path.glob("results/**/config.yaml"))


# ------------------------------------------------------------------ 3. caches without integrity
def test_an_episode_cache_entry_is_verified_and_a_bad_one_is_played_again(tmp_path, capsys):
    from cskill.evaluation import LocalEvaluator
    from cskill.study import episode_cache
    from cskill.study.stats import evaluate_networks

    domain = Domain(load_domain("fb"))
    net = read_network(_network(tmp_path / "r" / "final" / "network.pt"))
    tasks = domain.fixed_tasks(np.repeat(domain.nominal()[None], 3, 0), 1, 5)
    ev = LocalEvaluator(domain)
    cache = tmp_path / "cache"
    truth = evaluate_networks([net], domain, tasks, ev, cache_dir=cache)
    (entry,) = cache.glob("*.npz")
    with np.load(entry) as z:
        stored = {k: z[k] for k in z.files}
    forged = {k: v for k, v in stored.items() if k != episode_cache.DIGEST}
    forged["f0"] = np.full_like(forged["f0"], -123.0)  # fabricated scores
    cases = {
        "its digest does not match": {**forged, episode_cache.DIGEST: stored[episode_cache.DIGEST]},
        "its digest does not match ": forged,  # no digest at all
        "no column f1": {k: v for k, v in stored.items() if k not in ("f1", episode_cache.DIGEST)},
    }
    for why, table in cases.items():
        np.savez(entry, **table)
        capsys.readouterr()
        again = evaluate_networks([net], domain, tasks, ev, cache_dir=cache)
        np.testing.assert_array_equal(again["f0"], truth["f0"])  # played again, not the file's numbers
        assert f"warning: cache entry {entry}: {why.strip()}" in capsys.readouterr().out
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    again = evaluate_networks([net], domain, tasks, ev, cache_dir=cache)
    np.testing.assert_array_equal(again["f0"], truth["f0"])
    assert "unreadable" in capsys.readouterr().out
    evaluate_networks([net], domain, tasks, ev, cache_dir=cache)  # the rewritten entry is used, silently
    assert "warning" not in capsys.readouterr().out


def test_a_reference_cache_entry_is_verified_before_the_evaluation_uses_it(tmp_path):
    from cskill.study import references

    domain = Domain(load_domain("fb"))
    tasks = domain.fixed_tasks(np.repeat(domain.nominal()[None], 2, 0), 1, 3)
    said: list[str] = []
    first = references.evaluate(domain, tasks, tmp_path, progress=said.append)
    entries = sorted(tmp_path.glob("*.npz"))
    assert entries and said
    for entry in entries:
        entry.write_bytes(entry.read_bytes()[: len(entry.read_bytes()) // 2])
    said.clear()
    again = references.evaluate(domain, tasks, tmp_path, progress=said.append)
    assert any("unreadable" in s for s in said)
    for name in first:
        np.testing.assert_array_equal(again[name]["f0"], first[name]["f0"])


# ------------------------------------------------------------------ 4. the command line in every form
def test_precedence_holds_for_every_override_form_and_the_python_api():
    from cskill.checks import check_train, command_line_keys, resolve_train

    keys = command_line_keys(["+domain=drive", "evolution={population:8,generations:1}", "++seed=3", "~log"])
    assert {"evolution.population", "evolution.generations", "domain", "seed", "log"} <= keys
    cfg = TrainConfig(domain=load_domain("drive"))
    cfg.evolution.population, cfg.evolution.generations = 8, 1  # what Hydra composes from the dict override
    before = plain(cfg)
    assert resolve_train(cfg, keys).evolution.population == 8
    assert resolve_train(cfg).evolution.population == 8  # a Python caller's own value wins over the domain's 48
    assert resolve_train(TrainConfig(domain=load_domain("drive"))).evolution.population == 48
    check_train(cfg)
    assert plain(cfg) == before  # resolving and checking change nothing they are given


# ------------------------------------------------------------------ 5. study input
def test_one_run_is_one_run_however_it_is_spelled(tmp_path, monkeypatch):
    from cskill.study.runs import find_runs, load_networks

    run = tmp_path / "x"
    _network(run / "final" / "network.pt")
    _summary(run)
    monkeypatch.chdir(tmp_path)
    assert len(find_runs(["x", "x/", "./x", str(run)])) == 1
    copy = tmp_path / "x_seed1"
    _network(copy / "final" / "network.pt")
    _summary(copy)
    with pytest.raises(ValueError, match="are both s seed 0: a study counts one run per architecture and seed"):
        load_networks(["x", "x/", "x_seed1"])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"rule_met": "false"}', 'rule_met="false" must be bool'),
        ('{"seed": 1.5}', "seed=1.5 must be int"),
        ('{"rule_met_at": true}', "rule_met_at=true must be int or null"),
        ("[0]", "a JSON object is expected, not a list"),
        ("[" * 100_000 + "]" * 100_000, "not a readable run summary"),
        (None, "is not a file"),
    ],
)
def test_every_summary_field_a_study_reads_is_type_checked(tmp_path, content, message):
    from cskill.study.runs import load_networks

    run = tmp_path / "r"
    _network(run / "final" / "network.pt")
    path = run / "final" / "summary.json"
    if content is None:
        path.mkdir()
    else:
        path.write_text(content)
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        load_networks([run], include_unfinished=True)


# ------------------------------------------------------------------ 6. non-finite or absurd metadata
@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """A real two-generation FB run (population 8) whose checkpoint the tests below tamper with."""
    from cskill.trainer import Trainer

    run = tmp_path_factory.mktemp("trained") / "run"
    Trainer(_tiny_cfg(), run).run()
    return run


def _tiny_cfg() -> TrainConfig:
    cfg = TrainConfig(domain=load_domain("fb"), workers=1, validation_episodes=4)
    cfg.evolution.population, cfg.evolution.generations = 8, 2
    cfg.domain.episodes_per_task = 1
    cfg.log.checkpoint_every = 1
    cfg.progress = False
    return cfg


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m.update(stop_generation=float("nan")), "stop_generation=nan is not one of its 2 generations"),
        (lambda m: m.update(stop_generation=1e400), "stop_generation=inf is not one of its 2 generations"),
        (lambda m: m.update(stop_generation=1), "stop_genome is missing"),
        (lambda m: m.update(history="abc"), "history is not a list of its 2 generations"),
        (lambda m: m["history"][0].pop("time/env_steps"), r"history\[0\] is not a generation's record"),
        (lambda m: m["history"][1].update({"time/generation_s": -1.0}), "is not a finite count"),
    ],
)
def test_a_checkpoint_with_absurd_metadata_is_refused_in_one_line(trained_run, tmp_path, edit, message):
    import shutil

    from cskill.trainer import Trainer

    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    meta, arrays = checkpoint.load(run / "checkpoint.npz")
    edit(meta)
    checkpoint.write_atomic(run / "checkpoint.npz", checkpoint.dumps(meta, arrays))
    cfg = _tiny_cfg()
    cfg.evolution.generations = 3
    with pytest.raises(CheckpointError, match=message) as err:
        Trainer(cfg, run).run()
    assert "\n" not in str(err.value) and "left untouched" in str(err.value)


def test_a_checkpoint_that_would_inflate_is_refused_before_it_is_read(tmp_path):
    """3 MB on disk, gigabytes once inflated: a checksum-valid payload whose array member is deflated."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("__meta__.npy", _npy(np.frombuffer(b"{}", np.uint8)))
        with z.open("told.npy", "w", force_zip64=True) as f:  # streamed: the test never holds the inflated array
            f.write(_npy_header((300 * 2**17,)))  # 300 MB of float64
            zeros = bytes(1 << 20)
            for _ in range(300):
                f.write(zeros)
    payload = buf.getvalue()
    import hashlib

    path = tmp_path / "checkpoint.npz"
    path.write_bytes(checkpoint.MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)
    assert path.stat().st_size < 3_000_000
    with pytest.raises(CheckpointError, match="compressed or oversized arrays"):
        checkpoint.load(path)


def _npy(a: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.save(out, a)
    return out.getvalue()


def _npy_header(shape: tuple[int, ...]) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return out.getvalue()


# ------------------------------------------------------------------ 7. sizes before anything is allocated
def test_sizes_are_checked_before_anything_is_allocated_or_written(tmp_path):
    from cskill.trainer import Trainer

    run = tmp_path / "run"
    for change, key in [
        ({"population": 2_000_000_000}, "evolution.population=2000000000: a generation of"),
        ({"init_std": 1e300}, "evolution.init_std"),
    ]:
        cfg = TrainConfig(domain=load_domain("fb"), workers=1)
        for k, v in change.items():
            setattr(cfg.evolution, k, v)
        with pytest.raises(ConfigError, match=key):
            Trainer(cfg, run).run()
    cfg = TrainConfig(domain=load_domain("fb"), workers=1, validation_episodes=10_000_000_000)
    with pytest.raises(ConfigError, match="validation_episodes=10000000000: must be a whole number of episodes"):
        Trainer(cfg, run)
    assert not run.exists()  # nothing was written


def test_evaluate_and_agent_files_bound_their_sizes(tmp_path):
    from cskill import evaluate

    run = tmp_path / "r"
    _network(run / "final" / "network.pt")
    _summary(run)
    with pytest.raises(SystemExit):
        evaluate.main([str(run), "--episodes", "10000000000"])
    pytest.importorskip("sb3_contrib")
    from cskill.baseline.agent_file import AgentFileError, read_agent
    from cskill.baseline.trainer import BaselineTrainer
    from tests.test_baseline import _cfg

    BaselineTrainer(_cfg(total_timesteps=128), tmp_path / "a").run()
    path = tmp_path / "a" / "final" / "agent.pt"
    blob = torch.load(path, weights_only=True)
    blob["algo"]["n_stack"] = 700_000
    torch.save(blob, path)
    start = time.perf_counter()
    with pytest.raises(AgentFileError, match=r"its algo.n_stack=700000: must be in \[1, 1024\]"):
        read_agent(path)
    assert time.perf_counter() - start < 30  # refused from its numbers, not after building a 4.5 GB policy


def test_evaluate_help_shows_its_defaults(capsys):
    from cskill import evaluate

    with pytest.raises(SystemExit):
        evaluate.main(["--help"])
    out = capsys.readouterr().out
    assert "(default: 100)" in out and "(default: 2026)" in out


# ------------------------------------------------------------------ 8. one line, never a traceback
def test_reset_options_that_are_not_a_dict_say_so():
    import gymnasium

    import envs  # noqa: F401

    for env_id in ("cskill/FlappyBall-v0", "cskill/LunarLander-v0", "cskill/Driving-v0"):
        with pytest.raises(ValueError, match="reset options must be a dict"):
            gymnasium.make(env_id).reset(options="abc")


def test_a_network_with_env_kwargs_the_env_does_not_take_is_refused_naming_the_file(tmp_path):
    from cskill.network_file import policy_from_run

    for kwargs, why in [({"foo": 1}, "refuses them"), ({"render_mode": "human"}, "render_mode")]:
        d = load_domain("fb")
        d.env_kwargs = {**d.env_kwargs, **kwargs}
        run = tmp_path / str(len(why))
        _network(run / "final" / "network.pt", d)
        with pytest.raises(ValueError, match=rf"^{run}: .*{why}"):  # as envs.record and a study read it
            policy_from_run(run)


def _cli(*args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_AUDIODRIVER": "dummy"}
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.e2e
def test_the_command_lines_answer_bad_input_in_one_line(tmp_path):
    cases = [
        (["-m", "envs.record", "--env", "cskill/Nope-v0", "--out", str(tmp_path / "a.gif")], "--env cskill/Nope-v0"),
        (["-m", "envs.record", "--seed", "-1", "--out", str(tmp_path / "a.gif")], "--seed: must be an integer"),
        (["train.py", "+domain=fb", "+domain.env_kwargs.foo=1", f"hydra.run.dir={tmp_path / 'r'}"], "refuses them"),
    ]
    for args, message in cases:
        res = _cli(*args)
        assert res.returncode != 0 and message in res.stderr, res.stderr[-800:]
        assert "Traceback" not in res.stderr
    res = _cli("-m", "envs.record", "--out", str(tmp_path / "x.MP4"), "--steps", "3")
    assert res.returncode == 0 and (tmp_path / "x.MP4").stat().st_size > 0, res.stderr[-800:]


def test_plot_curve_refuses_a_huge_field_or_a_nested_config_in_one_line(tmp_path):
    import plot_curve

    run = tmp_path / "r"
    run.mkdir()
    (run / "config.yaml").write_text((ROOT / "results" / "fb" / "cs_seed0" / "config.yaml").read_text())
    (run / "curve.csv").write_text("generation,x\n1," + "9" * 200_000 + "\n")
    with pytest.raises(SystemExit, match="not a readable learning curve"):
        plot_curve.main([str(run), "--out", str(tmp_path / "c.png")])
    (run / "curve.csv").write_text((ROOT / "results" / "fb" / "cs_seed0" / "curve.csv").read_text())
    (run / "config.yaml").write_text("arch: cs\nseed: 0\ndomain: {name: fb, objectives: [[1, [2]]]}\n")
    with pytest.raises(SystemExit, match="domain.objectives is not a list of objectives"):
        plot_curve.main([str(run), "--out", str(tmp_path / "c.png")])


def test_rescore_merge_checks_its_table_before_any_replay(tmp_path):
    import rescore_population

    table = tmp_path / "rescored.json"
    table.write_text('[1, 2, "x"]')
    start = time.perf_counter()
    with pytest.raises(SystemExit, match="is not a rescore table"):
        rescore_population.main([str(ROOT / "results" / "fb" / "cs_seed0"), "--merge", "--json", str(table)])
    assert time.perf_counter() - start < 20 and table.read_text() == '[1, 2, "x"]'


# ------------------------------------------------------------------ 9. a full disk at the end
def _with_file_size_limit(limit: int, fn) -> None:
    old_limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the kernel then fails the write with EFBIG
    try:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, old_limit[1]))
        fn()
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_limit)
        signal.signal(signal.SIGXFSZ, old_handler)


def test_final_and_study_files_are_written_atomically_under_a_full_disk(tmp_path):
    from cskill.study.pipeline import dump_json, save_table

    pop = tmp_path / "population.npz"
    checkpoint.savez_atomic(pop, X=np.zeros((2, 2)))
    summary = tmp_path / "summary.json"
    checkpoint.write_text_atomic(summary, '{"ok": 1}')
    stats = tmp_path / "stats.json"
    dump_json(stats, {"ok": 1})
    big = np.random.default_rng(0).normal(size=(1000, 100))
    with pytest.raises(CheckpointError, match="could not write the final population .*population.npz"):
        _with_file_size_limit(4096, lambda: checkpoint.savez_atomic(pop, "final population", X=big))
    with pytest.raises(CheckpointError, match="Free some disk space|could not write"):
        _with_file_size_limit(4096, lambda: dump_json(stats, {"big": big.tolist()}))
    with pytest.raises(CheckpointError):
        _with_file_size_limit(4096, lambda: save_table(tmp_path / "episodes.npz", {"f0": big.ravel()}, []))
    np.testing.assert_array_equal(np.load(pop)["X"], np.zeros((2, 2)))  # the previous complete state
    assert json.loads(stats.read_text()) == {"ok": 1} and json.loads(summary.read_text()) == {"ok": 1}
    assert not (tmp_path / "episodes.npz").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["population.npz", "stats.json", "summary.json"]


# ------------------------------------------------------------------ 10. the study's lock is the trainer's
_HAMMER = """
import os, sys, time
from pathlib import Path
from cskill.run import RunDirBusy, RunLock
d, log, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
got = 0
fd = os.open(log, os.O_WRONLY | os.O_APPEND)
while got < n:
    try:
        with RunLock(d, choose="out="):
            os.write(fd, b"+\\n")
            time.sleep(0.0002)  # held a moment: a second holder would write between the two
            os.write(fd, b"-\\n")
            got += 1
    except RunDirBusy:
        time.sleep(0.0005)
"""


def test_a_lock_never_has_two_holders(tmp_path):
    log = tmp_path / "log"
    log.write_text("")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen([sys.executable, "-c", _HAMMER, str(tmp_path / "d"), str(log), "400"], env=env)
        for _ in range(3)
    ]
    assert all(p.wait(timeout=300) == 0 for p in procs)
    lines = log.read_text().split()
    assert len(lines) == 2 * 3 * 400
    assert lines == ["+", "-"] * (3 * 400)  # every holder left before the next came in
    assert (tmp_path / "d" / ".lock").exists()  # the file stays; only the kernel lock is released


# ------------------------------------------------------------------ 11. the state_dict must be the genome's
def test_a_network_whose_state_dict_disagrees_with_its_genome_is_refused(tmp_path):
    path = _network(tmp_path / "r" / "final" / "network.pt")
    read_network(path)  # as written: the two agree

    def garbage(blob):
        k = next(iter(blob["state_dict"]))
        blob["state_dict"][k] = torch.full_like(blob["state_dict"][k], 7.0)

    _edit_network(path, garbage)
    with pytest.raises(NetworkFileError, match="state_dict's .* differs from its genome's"):
        read_network(path)
    _edit_network(path, lambda b: b.update(state_dict={"x": torch.zeros(1)}))
    with pytest.raises(NetworkFileError, match="is not the module of its genome"):
        read_network(path)


# ------------------------------------------------------------------ 12. SIGTERM before the first generation
@pytest.mark.e2e
def test_sigterm_before_the_first_generation_names_no_checkpoint(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "train.py", "+domain=ll", "workers=1", "evolution.population=400", f"hydra.run.dir={run}"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    for line in proc.stdout:  # the run has started: its first generation (6,000 LL episodes) takes a while
        if line.startswith("run directory:"):
            break
    time.sleep(3)  # into the first generation, well before its end
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert not (run / "checkpoint.npz").exists()
    assert "no generation had finished, so there is no checkpoint" in err
    assert "checkpoint of generation 0" not in err
