"""One baseline training run: SB3 learning in rounds, rule checks, checkpoints, resume, the final agent.

Training goes in rounds of ``check_every`` env steps (rounded up to whole rollouts,
``n_steps x n_envs``). After each round the deterministic policy plays one fresh
generation's training tasks through the rollout engine (the same episodes' kind as an
evolved individual is scored on); when its mean scores meet the domain's stopping
rule, the run stops (``stop_early``). Checkpoints (SB3's ``model_STEP.zip`` and a small
JSON state naming it) are written every ``checkpoint_every`` env steps and at the end; a
resumed run continues from the last one with fresh envs (deterministic given the
checkpoint, not identical to an uninterrupted run: the envs' episodes restart).
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cskill import checkpoint, streams
from cskill.baseline import agents
from cskill.baseline.agent_file import FILE, AgentSpec, save_agent
from cskill.checkpoint import CheckpointError, write_atomic
from cskill.checks import check_baseline, resolve_baseline
from cskill.config import BaselineConfig, Sampling, free_on_resume, plain
from cskill.dashboard import Dashboard
from cskill.domain import Domain
from cskill.evaluation import LocalEvaluator
from cskill.run import Progress, RunSkeleton, code_version, flatten, validate
from cskill.summary import BASELINE, RunSummary

STATE = "state.json"
MODEL_NAME = re.compile(r"model_[0-9]{1,15}\.zip")  # the only files a checkpoint's state may name


def is_free(key: str) -> bool:
    """True for a setting that may change between a checkpoint and its resumption (the schema's marks:
    :func:`cskill.config.free_on_resume`)."""
    return free_on_resume(BaselineConfig, "baseline", key)


class BaselineTrainer(RunSkeleton):
    """``BaselineTrainer(cfg, run_dir).run()``: trains, or resumes from ``run_dir/checkpoint/``
    (:class:`cskill.run.RunSkeleton`)."""

    unit = "env step"
    temp_folders = (".", "final", "checkpoint")

    def __init__(
        self,
        cfg: BaselineConfig,
        run_dir: Path,
        hydra_files: dict[str, str] | None = None,
        given: frozenset[str] | None = None,
    ):
        # given: the keys the command line set (they win); None: a Python caller's, whose changed values win
        cfg, self.applied = resolve_baseline(cfg, given)
        check_baseline(cfg)
        self.cfg, self.run_dir, self.hydra_files = cfg, Path(run_dir), hydra_files or {}
        self.plain = plain(cfg)
        self.domain = Domain(cfg.domain)
        self.algo = cfg.algo
        self.seed = cfg.seed
        self.ckpt = self.run_dir / "checkpoint"
        self.rollout = cfg.algo.n_steps * cfg.n_envs
        self.label = f"{self.domain.name}/{self.algo.name}/seed{cfg.seed}"

    # ------------------------------------------------------------ checkpoint
    def _read_checkpoint(self) -> dict[str, Any] | None:
        path = self.ckpt / STATE
        if not path.exists() and not path.is_symlink():
            return None
        fix = "it was left untouched. Move the checkpoint/ folder away to start afresh"
        if path.is_symlink() or not path.is_file():
            raise CheckpointError(f"{path} is not a plain file; {fix}")
        try:
            state = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError, RecursionError) as err:
            raise CheckpointError(f"{path} is not a readable baseline checkpoint ({str(err)[:80]}); {fix}") from None
        if not isinstance(state, dict) or not isinstance(state.get("config"), dict):
            raise CheckpointError(f"{path} is not a baseline checkpoint (no config mapping); {fix}")
        steps = state.get("timesteps")
        if not isinstance(steps, int) or isinstance(steps, bool) or not 0 <= steps <= 10**15:
            raise CheckpointError(f"{path}: timesteps={str(steps)[:40]!r} is not a whole number of env steps; {fix}")
        model = state.get("model")
        if not isinstance(model, str) or not MODEL_NAME.fullmatch(model) or (self.ckpt / model).is_symlink():
            raise CheckpointError(
                f"{path}: model={str(model)[:80]!r} is not a checkpoint of this run (model_STEP.zip in {self.ckpt}); "
                + fix
            )
        if not (self.ckpt / model).is_file():
            raise CheckpointError(
                f"the model {model!r} that {path} names is missing; move the checkpoint/ folder away to start afresh"
            )
        for key, kind in (("checks", list), ("rule_met_at", (int, type(None))), ("train_seconds", (int, float))):
            if key in state and not isinstance(state[key], kind):
                raise CheckpointError(f"{path}: {key}={str(state[key])[:40]!r} has the wrong type; {fix}")
        checkpoint.check_compatible(flatten(state["config"]), flatten(self.plain), is_free)
        return state

    def _write_checkpoint(self, model, state: dict[str, Any]) -> None:
        """SB3's model under a name of its own, then the state naming it (atomic): a kill between the two leaves
        the previous pair intact; the model the state no longer names is removed last."""
        self.ckpt.mkdir(parents=True, exist_ok=True)
        old = state.get("model")
        state["model"] = f"model_{state['timesteps']}.zip"
        tmp = self.ckpt / f".{state['model']}.tmp.zip"
        model.save(str(tmp))
        tmp.replace(self.ckpt / state["model"])
        write_atomic(self.ckpt / STATE, json.dumps(state, indent=1).encode(), what="checkpoint state")
        if isinstance(old, str) and MODEL_NAME.fullmatch(old) and old != state["model"]:  # only this run's own
            (self.ckpt / old).unlink(missing_ok=True)

    # ------------------------------------------------------------------ run
    def _model(self, state: dict[str, Any] | None):
        from stable_baselines3.common.logger import configure

        cfg = self.cfg
        start = 0 if state is None else int(state["timesteps"])
        venv = agents.make_vec_env(self.domain, self.algo, cfg.n_envs, cfg.seed, start)
        model = agents.new_model(self.domain, self.algo, venv, cfg.seed)
        if state is not None:
            # SB3's zip is read for its tensors only (its .pth files, with weights_only=True): the model is built
            # from this run's config, never from the zip's pickled data, so a file there cannot run code
            agents.set_reward_scale(venv, state.get("reward_scale"))
            try:
                model.set_parameters(str(self.ckpt / state["model"]), exact_match=True, device="cpu")
            except Exception as err:
                raise CheckpointError(
                    f"{self.ckpt / state['model']} does not hold this run's policy "
                    f"({type(err).__name__}: {err}); it was left untouched. Move the checkpoint/ "
                    "folder away to start afresh"
                ) from None
            model.num_timesteps = int(state["timesteps"])
            model._n_updates = int(state.get("n_updates", 0))
            model.set_random_seed(streams.int_seed(streams.baseline_policy(cfg.seed, start)))
        model.set_logger(configure(str(self.run_dir / "tb"), ["tensorboard"]))
        return model

    def _resuming(self, state: dict[str, Any] | None) -> str | None:
        return f"resuming at env step {state['timesteps']}" if state and state["timesteps"] else None

    def _start(self, state: dict[str, Any] | None) -> None:
        import torch

        torch.set_num_threads(1)
        cfg = self.cfg
        self.state = state or {
            "config": self.plain,
            "timesteps": 0,
            "checks": [],
            "rule_met_at": None,
            "train_seconds": 0.0,
            "done": False,
        }
        if self.applied:
            print(
                "the domain's own settings replace the algo's defaults: "
                + ", ".join(f"algo.{k}={cfg.domain.baseline[k]}" for k in self.applied)
                + " (set algo.KEY=... to change one)",
                flush=True,
            )
        self.model = self._model(self.state if self.state["timesteps"] else None)
        self.board = Dashboard(self.run_dir / "tb", purge_step=self.state["timesteps"] or None)
        if not self.state["timesteps"]:
            self.board.text("config", "```\n" + yaml.safe_dump(self.plain, sort_keys=False) + "\n```")
        self.evaluator = LocalEvaluator(self.domain)
        self.every = -(-cfg.check_every // self.rollout) * self.rollout
        self.next_ckpt = (self.state["timesteps"] // cfg.checkpoint_every + 1) * cfg.checkpoint_every
        self.logger = _objective_logger(self.domain)

    def _progress(self) -> Progress:
        return Progress(self.label, self.cfg.total_timesteps, self.state["timesteps"], self.unit, self.cfg.progress)

    def _done(self) -> bool:
        return self.state["done"] or self.state["timesteps"] >= self.cfg.total_timesteps

    def _round(self) -> tuple[int, dict[str, float]]:
        cfg, state, model = self.cfg, self.state, self.model
        t0 = time.perf_counter()
        model.learn(
            min(self.every, cfg.total_timesteps - state["timesteps"]), callback=self.logger, reset_num_timesteps=False
        )
        state["train_seconds"] += time.perf_counter() - t0
        state["timesteps"] = int(model.num_timesteps)
        state["reward_scale"] = agents.reward_scale(model.get_env())
        state["n_updates"] = int(getattr(model, "_n_updates", 0))
        check = self._check(model, self.evaluator, len(state["checks"]))
        check.update(self.logger.pop())
        state["checks"].append(check)
        self.board.scalars({f"eval/{k}": v for k, v in check.items() if k.startswith("check_")}, check["timesteps"])
        if check["meets_stop"] and state["rule_met_at"] is None:
            state["rule_met_at"] = check["timesteps"]
        state["done"] = state["rule_met_at"] is not None and cfg.stop_early
        return check["timesteps"], {k[6:]: v for k, v in check.items() if k.startswith("check_")}

    def _report(self, progress: Progress, position: int, scores: dict[str, float]) -> None:
        progress.update(position, scores, prefix="check ")

    def _save_due(self) -> bool:
        return self.state["timesteps"] >= self.next_ckpt or self._done()

    def _save(self) -> None:
        self._write_checkpoint(self.model, self.state)
        self.next_ckpt = (self.state["timesteps"] // self.cfg.checkpoint_every + 1) * self.cfg.checkpoint_every

    def _keep(self, err: BaseException) -> str:
        return (
            f"interrupted: the last checkpoint ({self.ckpt}) holds env step {_saved_steps(self.ckpt)}; "
            + self.resume_hint
        )

    def _close(self, interrupted: bool) -> None:
        try:
            self.board.close()
        finally:
            self.model.get_env().close()

    def _check(self, model, evaluator: LocalEvaluator, k: int) -> dict[str, Any]:
        """The current deterministic policy on one fresh generation's training tasks."""
        d = self.domain
        tasks = d.training_tasks(streams.rng(streams.baseline_check(self.cfg.seed, k)), Sampling.per_episode)
        t0 = time.perf_counter()
        table = evaluator.evaluate(self.spec(model), tasks)
        scores = d.scores(table, 1)
        out = {
            "timesteps": int(model.num_timesteps),
            "seconds": time.perf_counter() - t0,
            "env_steps": int(table["length"].sum()),
            **{f"check_{name}": float(scores[0, j]) for j, name in enumerate(d.obj_names)},
            "meets_stop": bool(d.meets_stop(scores)[0]),
        }
        return out

    def spec(self, model) -> AgentSpec:
        return AgentSpec(
            f"{self.algo.name}/seed{self.cfg.seed}",
            plain(self.algo),
            {k: v.detach().clone() for k, v in model.policy.state_dict().items()},
        )

    def _finish(self) -> tuple[RunSummary, list[dict]]:
        cfg, d, model, state, evaluator = self.cfg, self.domain, self.model, self.state, self.evaluator
        final = self.run_dir / "final"
        final.mkdir(exist_ok=True)
        save_agent(final / FILE, model.policy, self.algo, cfg.domain, cfg.seed, state["timesteps"])
        validation = validate(
            d,
            evaluator,
            self.spec(model),
            cfg.seed,
            cfg.validation_episodes,
            Sampling.per_episode,
        )
        checks = state["checks"]
        summary = RunSummary(
            kind=BASELINE,
            domain=d.name,
            arch=self.algo.name,
            algo=self.algo.kind.value,
            seed=cfg.seed,
            protocol="baseline",
            timesteps=state["timesteps"],
            rule_met=state["rule_met_at"] is not None,
            rule_met_at=state["rule_met_at"],
            stopped_by_rule=state["done"],
            stop_early=bool(cfg.stop_early),
            final={k[6:]: v for k, v in checks[-1].items() if k.startswith("check_")} if checks else {},
            final_scores_are="the last rule check: one fresh generation's training tasks",
            validation=validation,
            wall_time_s=float(state["train_seconds"]),
            check_seconds=float(sum(c["seconds"] for c in checks)),
            env_steps=int(state["timesteps"]),
            eval_env_steps=int(sum(c["env_steps"] for c in checks) + validation["env_steps"]),
            n_params=int(sum(v.numel() for v in model.policy.state_dict().values())),
            algo_config=plain(self.algo),
            code=code_version(),
        )
        self.board.hparams(
            {"domain": d.name, "arch": self.algo.name, "seed": cfg.seed, "protocol": "baseline"},
            {f"validation/{k}": v["mean"] for k, v in validation["scores"].items()},
        )
        print(f"final agent: {final / FILE}  (stopping rule {summary.rule})")
        print(
            f"validation on {validation['episodes']} fresh episodes: "
            + ", ".join(f"{k} {v['mean']:.3f}" for k, v in validation["scores"].items())
        )
        return summary, checks


def _saved_steps(ckpt: Path) -> int:
    try:
        return int(json.loads((ckpt / STATE).read_text())["timesteps"])
    except (OSError, ValueError, KeyError):
        return 0


def _objective_logger(domain: Domain):
    """An SB3 callback: the domain's objectives of the training episodes that ended (``train_NAME`` means)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ObjectiveLogger(BaseCallback):
        def __init__(self):
            super().__init__()
            self.values: dict[str, list[float]] = {o.name: [] for o in domain.objectives}

        def _on_step(self) -> bool:
            for i in np.flatnonzero(self.locals["dones"]):  # the few envs whose task just ended
                for ep in self.locals["infos"][i].get("inner_episodes", ()):
                    for o in domain.objectives:
                        self.values[o.name].append(_value(ep, o.source))
            return True

        def _on_rollout_end(self) -> None:
            for name, v in self.values.items():
                if v:
                    self.logger.record(f"train/{name}", float(np.mean(v[-100:])))

        def pop(self) -> dict[str, float]:
            out = {f"train_{k}": float(np.mean(v)) if v else float("nan") for k, v in self.values.items()}
            for v in self.values.values():
                v.clear()
            return out

    return ObjectiveLogger()


def _value(ep: dict, source: str) -> float:
    if source == "return":
        return float(ep["return"])
    if source == "length":
        return float(ep["length"])
    return float(ep["final_info"][source[5:]])
