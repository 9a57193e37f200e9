"""One training run: generations, logs, tables, checkpoints, resume, and the final network."""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from tqdm import tqdm

from cskill import checkpoint
from cskill.dashboard import Dashboard, generation_stats, pareto_figure
from cskill.domain import Domain
from cskill.evolution import Evolution, Generation
from cskill.networks import count_params, genome_to_module
from cskill.rollout import make_evaluator

# settings that may change between a checkpoint and its resumption: they do not change the evolution
FREE_KEYS = {"evolution.generations", "workers", "stop_early", "domain.action_labels", "domain.behaviour_task",
             "domain.general_episodes"}


def is_free(key: str) -> bool:
    """True for a setting that only affects logging, the study, or how long the run goes on."""
    return (key in FREE_KEYS or key.startswith("log.") or key.startswith("domain.behaviour_task.")
            or key.endswith((".general", ".grid_steps")))


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.update(flatten(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


class Trainer:
    """``Trainer(cfg, run_dir).run()``: evolves, or resumes from ``run_dir/checkpoint.pkl``."""

    def __init__(self, cfg: dict[str, Any], run_dir: Path):
        self.cfg, self.run_dir = cfg, Path(run_dir)
        self.domain = Domain(cfg["domain"])
        self.arch = cfg["arch"]["name"]
        self.n_params = count_params(self.arch, cfg["domain"]["obs_size"], cfg["domain"]["n_actions"])
        self.ckpt = self.run_dir / "checkpoint.pkl"
        (self.run_dir / "tables").mkdir(parents=True, exist_ok=True)

    # ------------------------------------------------------------------ run
    def run(self) -> dict[str, Any]:
        """Evolve to the stopping rule or the generation limit; save and return the final summary."""
        evo, history, resumed = self._start()
        (self.run_dir / "config.yaml").write_text(yaml.safe_dump(self.cfg, sort_keys=False))
        board = Dashboard(self.run_dir / "tb", purge_step=evo.generation if resumed else None)
        if not resumed:
            board.text("config", "```\n" + yaml.safe_dump(self.cfg, sort_keys=False) + "\n```")
        evaluator = make_evaluator(self.domain, self.arch, self.cfg["workers"])
        total = self.cfg["evolution"]["generations"]
        bar = tqdm(total=total, initial=evo.generation, desc=f"{self.domain.name}/{self.arch}/seed{self.cfg['seed']}",
                   disable=not self.cfg["log"]["progress"], unit="gen", dynamic_ncols=True)
        stopped, snapshot, saved, interrupted = resumed and self._rule_met(evo), None, True, False
        previous = signal.signal(signal.SIGTERM, _interrupt)
        try:
            while evo.generation < total and not stopped:
                gen, stats = self._generation(evo, evaluator, board)
                history.append(stats)
                snapshot, saved = checkpoint.dumps(self._state(evo, history)), False
                stopped = self._rule_met(evo)
                if stopped or evo.generation % self.cfg["log"]["checkpoint_every"] == 0 or evo.generation == total:
                    checkpoint.write(self.ckpt, snapshot)
                    saved = True
                bar.set_postfix({k.split("/")[1]: round(v, 3) for k, v in stats.items() if k.endswith("_best")})
                bar.update(1)
        except KeyboardInterrupt:
            interrupted = True
            if not saved:  # keep every finished generation; never a half-done one
                checkpoint.write(self.ckpt, snapshot)
            print(f"\ninterrupted: checkpoint of generation {len(history)} in {self.ckpt}; "
                  "run the same command again to resume", file=sys.stderr)
            raise
        finally:
            signal.signal(signal.SIGTERM, previous)
            bar.close()
            evaluator.close(force=interrupted)
        summary = self._finish(evo, history, stopped, board)
        board.close()
        return summary

    def _start(self) -> tuple[Evolution, list, bool]:
        if self.ckpt.exists():
            state = checkpoint.load(self.ckpt)
            checkpoint.check_compatible(flatten(state["config"]), flatten(self.cfg), is_free)
            return state["evolution"], state["history"], True
        evo = Evolution(self.cfg["evolution"], self.domain, self.n_params, self.cfg["seed"])
        return evo, [], False

    def _generation(self, evo: Evolution, evaluator, board: Dashboard) -> tuple[Generation, dict]:
        start = time.perf_counter()
        gen = evo.step(evaluator)
        seconds = time.perf_counter() - start
        stats = generation_stats(self.domain, gen.scores)
        stats["time/generation_s"] = seconds
        stats["time/rollout_steps_per_s"] = gen.steps / seconds
        board.scalars(stats, gen.index)
        every = self.cfg["log"]["pareto_image_every"]
        if every and gen.index % every == 0:
            board.figure("pareto/population", pareto_figure(self.domain, gen.scores, gen.index), gen.index)
        if self.cfg["log"]["tables_every"] and gen.index % self.cfg["log"]["tables_every"] == 0:
            np.savez_compressed(self.run_dir / "tables" / f"gen_{gen.index:05d}.npz", **gen.table)
        return gen, {"generation": gen.index, **stats}

    def _rule_met(self, evo: Evolution) -> bool:
        """The stopping rule holds for the current population (a finished run stays finished)."""
        pop = evo.algorithm.pop
        return bool(self.cfg["stop_early"] and pop is not None and self.domain.should_stop(self.domain.to_min(pop.get("F"))))

    def _state(self, evo: Evolution, history: list) -> dict[str, Any]:
        return {"config": self.cfg, "evolution": evo, "history": history}

    # --------------------------------------------------------------- final
    def _finish(self, evo: Evolution, history: list, stopped: bool, board: Dashboard) -> dict[str, Any]:
        pop = evo.algorithm.pop
        X = pop.get("X").astype(np.float32)
        scores = self.domain.to_min(pop.get("F"))
        best = self.domain.select_final(scores)
        final = self.run_dir / "final"
        final.mkdir(exist_ok=True)
        d = self.cfg["domain"]
        net = genome_to_module(X[best], self.arch, d["obs_size"], d["n_actions"])
        names = self.domain.obj_names
        result = {name: float(scores[best, j]) for j, name in enumerate(names)}
        torch.save({"state_dict": net.state_dict(), "arch": self.arch, "n_obs": d["obs_size"],
                    "n_act": d["n_actions"], "genome": torch.from_numpy(X[best]), "scores": result,
                    "domain": d, "seed": self.cfg["seed"], "generation": evo.generation}, final / "network.pt")
        front_X, front_scores = evo.pareto_front()
        np.savez_compressed(final / "population.npz", X=X, scores=scores, objectives=np.array(names))
        np.savez_compressed(final / "pareto.npz", X=front_X, scores=front_scores, objectives=np.array(names))
        summary = {"domain": self.domain.name, "arch": self.arch, "seed": self.cfg["seed"],
                   "generations": evo.generation, "stopped_by_rule": bool(stopped), "final": result,
                   "final_is_safe": bool(self.domain.safe(scores[best:best + 1])[0]),
                   "wall_time_s": float(sum(h["time/generation_s"] for h in history))}
        (final / "summary.json").write_text(json.dumps(summary, indent=2))
        board.hparams({"domain": self.domain.name, "arch": self.arch, "seed": self.cfg["seed"]},
                      {f"final/{k}": v for k, v in result.items()})
        return summary


def load_network(path: str | Path):
    """Load a saved final network as a plain ``nn.Module`` (``ContextSkillNet``)."""
    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
        net = genome_to_module(blob["genome"], blob["arch"], blob["n_obs"], blob["n_act"])
    except (OSError, KeyError, RuntimeError, ValueError) as err:
        raise ValueError(f"{path} is not a readable cskill network ({err})") from err
    return net
