"""One training run: generations, logs, tables, checkpoints, resume, the final network and its validation."""

from __future__ import annotations

import io
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from tqdm import tqdm

from cskill import checkpoint, streams
from cskill.checks import check_train, resolve_train
from cskill.config import ConfigError, EvaluatorKind, TrainConfig, free_on_resume, plain
from cskill.dashboard import Dashboard, pareto_figure
from cskill.domain import Domain
from cskill.evaluation import Evaluator, EvaluatorError, make_evaluator
from cskill.evolution import Evolution, Generation, ReplayError
from cskill.limits import evolution_size_errors
from cskill.metrics import generation_stats
from cskill.network_file import save_network
from cskill.networks import count_params
from cskill.run import (
    RunLock,
    code_version,
    flatten,
    interruptible,
    validate,
    write_config,
    write_curve,
)
from cskill.writer import Writer

RECHECK_SETS = 5


def is_free(key: str) -> bool:
    """True for a setting that may change between a checkpoint and its resumption: one the schema marks as
    changing no result (how long the run goes on, where it is evaluated, what it logs) or one a training run
    never reads (:func:`cskill.config.free_on_resume`)."""
    return free_on_resume(TrainConfig, "train", key)


class Trainer:
    """``Trainer(cfg, run_dir).run()``: evolves, or resumes from ``run_dir/checkpoint.npz``.

    The config is checked and the checkpoint read before anything is written; the run
    directory is then locked (one writer) for the whole run.
    """

    resume_hint = "run the same command again to resume"  # a sweep's command line sets its own

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: Path,
        hydra_files: dict[str, str] | None = None,
        given: frozenset[str] | None = None,
    ):
        # given: the keys the command line set (they win over the domain's own); None: a Python caller's config,
        # whose values that differ from the defaults win
        cfg = resolve_train(cfg, given)
        check_train(cfg)
        self.cfg, self.run_dir, self.hydra_files = cfg, Path(run_dir), hydra_files or {}
        self.plain = plain(cfg)
        self.domain = Domain(cfg.domain)
        self.arch = cfg.arch.value
        self.n_params = count_params(self.arch, self.domain.n_obs, self.domain.n_act)
        per_individual = self.domain.training_tasks(np.random.default_rng(0)).n_episodes  # one generation's tasks
        too_big = evolution_size_errors(cfg.evolution.population, self.n_params, per_individual)
        if too_big:  # before anything is allocated or written
            raise ConfigError("invalid settings:\n  " + too_big[0])
        self.ckpt = self.run_dir / "checkpoint.npz"

    # ------------------------------------------------------------------ run
    def run(self) -> dict[str, Any]:
        """Evolve to the stopping rule or the generation limit; save and return the final summary."""
        state = self._read_checkpoint()
        self.domain.check_env(self.cfg.seed)  # the env plays as its domain says, before a write
        with RunLock(self.run_dir):
            self._remove_stale_temp_files()
            self._write_config()
            return self._run(state)

    def _remove_stale_temp_files(self) -> None:
        """Temp files of a writer that was killed mid-write (SIGKILL, power cut): ours now, as we hold the lock."""
        for folder in (self.run_dir, self.run_dir / "tables", self.run_dir / "final"):
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def _read_checkpoint(self) -> dict[str, Any] | None:
        if not self.ckpt.exists():
            return None
        meta, arrays = checkpoint.load(self.ckpt)
        try:
            checkpoint.check_compatible(flatten(meta["config"]), flatten(self.plain), is_free)
            evo = Evolution.restore(
                self.cfg.evolution,
                self.n_params,
                self.cfg.seed,
                self.cfg.protocol,
                meta["evolution"],
                {k[4:]: v for k, v in arrays.items() if k.startswith("evo_")},
            )
            genome = arrays.get("stop_genome")
            history = _checked_history(meta["history"], evo.generation)
            stop_at = meta["stop_generation"]
            if stop_at is not None and (
                not isinstance(stop_at, int) or isinstance(stop_at, bool) or not 0 <= stop_at < evo.generation
            ):
                raise ValueError(f"stop_generation={str(stop_at)[:40]} is not one of its {evo.generation} generations")
            if stop_at is not None and (genome is None or genome.shape != (self.n_params,)):
                raise ValueError(f"stop_genome is missing or not of {self.n_params} genes")
            if genome is not None and not np.isfinite(genome).all():
                raise ValueError("stop_genome has non-finite genes")
            return {
                "evolution": evo,
                "history": history,
                "stop_generation": stop_at,
                "stop_genome": None if genome is None else genome.astype(np.float32),
            }
        except (KeyError, TypeError, ValueError, ReplayError) as err:
            raise checkpoint.CheckpointError(
                f"{self.ckpt} cannot be resumed ({type(err).__name__}: {err}); it was "
                "left untouched. Move it away to start afresh"
            ) from None

    def _write_config(self) -> None:
        (self.run_dir / "tables").mkdir(parents=True, exist_ok=True)
        write_config(self.run_dir, self.plain, self.hydra_files)

    def _run(self, state: dict[str, Any] | None) -> dict[str, Any]:
        cfg = self.cfg
        if state is None:
            evo, history, stop_at = Evolution(cfg.evolution, self.n_params, cfg.seed), [], None
            self.stop_genome = None
        else:
            evo, history, stop_at = state["evolution"], state["history"], state["stop_generation"]
            self.stop_genome = state.get("stop_genome")
        print(
            f"run directory: {self.run_dir}  ({self.domain.name}/{self.arch}/seed{cfg.seed}, protocol "
            f"{cfg.protocol.value}, {'resuming at generation ' + str(evo.generation) if state else 'new run'}; "
            f"{self.resume_hint})",
            flush=True,
        )
        board = Dashboard(self.run_dir / "tb", purge_step=evo.generation if state else None)
        if state is None:
            board.text("config", "```\n" + yaml.safe_dump(self.plain, sort_keys=False) + "\n```")
            board.text("protocol", f"protocol={cfg.protocol.value}, tasks.sampling={cfg.tasks.sampling.value}")
        evaluator = make_evaluator(self.domain, cfg.workers, cfg.evaluator)
        remote = cfg.evaluator.kind is EvaluatorKind.ray  # a cluster may vanish with the process: save every generation
        progress = _Progress(cfg, evo.generation, f"{self.domain.name}/{self.arch}/seed{cfg.seed}")
        finished = lambda: stop_at is not None and cfg.stop_early  # noqa: E731
        saved_at, interrupted = len(history), False
        writer = Writer()  # tables, TensorBoard and checkpoints written while the next generation is evaluated
        try:
            with interruptible() as stop:  # SIGTERM stops as Ctrl-C does, wherever it lands
                while evo.generation < cfg.evolution.generations and not finished():
                    stop.check()  # a signal whose exception Python had to drop
                    gen, stats = self._generation(evo, evaluator, board, writer)
                    if stop_at is None and self.domain.meets_stop(gen.evaluated).any():
                        met = np.flatnonzero(self.domain.meets_stop(gen.evaluated))
                        self.stop_genome = gen.genomes[met[0]].copy()  # the first individual that met it
                        stop_at = gen.index
                    history.append(stats)  # the generation is finished once it is in the history
                    if (
                        finished()
                        or evo.generation % cfg.log.checkpoint_every == 0
                        or remote
                        or evo.generation == cfg.evolution.generations
                    ):
                        writer.submit(checkpoint.write_atomic, self.ckpt, self._state(evo, history, stop_at))
                        saved_at = len(history)
                    progress.update(stats)
                writer.flush()
        except (KeyboardInterrupt, EvaluatorError) as err:
            interrupted = True
            writer.flush()  # every finished generation's files, in order, before the checkpoint below
            if saved_at != len(history):  # keep every finished generation; never a half-done one
                checkpoint.write_atomic(self.ckpt, self._state(evo, history, stop_at))
            what = "interrupted" if isinstance(err, KeyboardInterrupt) else f"evaluation failed: {err}"
            kept = (
                f"checkpoint of generation {len(history)} in {self.ckpt}; {self.resume_hint}"
                if history
                else "no generation had finished, so there is no checkpoint; the same command starts afresh"
            )
            print(f"\n{what}: {kept}", file=sys.stderr)
            raise
        finally:
            progress.close()
            writer.close()
            if interrupted:
                evaluator.close(force=True)
        try:
            summary = self._finish(evo, history, stop_at, board, evaluator)
        finally:
            evaluator.close()
            board.close()
        return summary

    def _generation(
        self, evo: Evolution, evaluator: Evaluator, board: Dashboard, writer: Writer
    ) -> tuple[Generation, dict]:
        """One generation (ask, evaluate, tell), its files handed to ``writer``."""
        cfg, start = self.cfg, time.perf_counter()
        gen = evo.step(evaluator, self.domain, self.arch, cfg.protocol, cfg.tasks.sampling)
        seconds = time.perf_counter() - start
        stats = generation_stats(self.domain, gen.scores, gen.evaluated)
        stats["time/generation_s"] = seconds
        stats["time/rollout_steps_per_s"] = gen.steps / seconds
        stats["time/env_steps"] = gen.steps
        writer.submit(self._write_generation, board, gen, dict(stats))
        return gen, {"generation": gen.index, **stats}

    def _write_generation(self, board: Dashboard, gen: Generation, stats: dict) -> None:
        """A generation's scalars, Pareto figure and per-episode table (on the writer's thread)."""
        cfg = self.cfg
        board.scalars(stats, gen.index)
        if gen.index % cfg.log.pareto_image_every == 0:
            board.figure("pareto/population", pareto_figure(self.domain, gen.scores, gen.index), gen.index)
        if gen.index % cfg.log.tables_every == 0:
            buf = io.BytesIO()
            np.savez_compressed(buf, **gen.table, protocol=cfg.protocol.value, sampling=cfg.tasks.sampling.value)
            checkpoint.write_atomic(self.run_dir / "tables" / f"gen_{gen.index:05d}.npz", buf.getvalue(), "table")

    def _state(self, evo: Evolution, history: list, stop_at: int | None) -> bytes:
        """The checkpoint's bytes after the generations in ``history`` (the finished ones: an interruption may
        come while the next is half told): plain data and number arrays, the evolution as its record of tells.
        Built only when written (every ``log.checkpoint_every`` generations, or on an interruption), so a
        generation does not pay for serializing a history that grows with the run."""
        n = len(history)
        meta, arrays = evo.state(n)
        arrays = {f"evo_{k}": v for k, v in arrays.items()}
        if stop_at is not None and stop_at >= n:  # met in a generation not finished: it is played again
            stop_at = None
        if stop_at is not None and self.stop_genome is not None:
            arrays["stop_genome"] = np.asarray(self.stop_genome, dtype=np.float32)
        return checkpoint.dumps(
            {"config": self.plain, "evolution": meta, "history": history, "stop_generation": stop_at}, arrays
        )

    # --------------------------------------------------------------- final
    def _finish(
        self, evo: Evolution, history: list, stop_at: int | None, board: Dashboard, evaluator: Evaluator
    ) -> dict[str, Any]:
        cfg, d = self.cfg, self.domain
        X, scores = evo.genomes(), evo.scores(d)
        best = d.select_final(scores)
        final = self.run_dir / "final"
        final.mkdir(exist_ok=True)
        result = {name: float(scores[best, j]) for j, name in enumerate(d.obj_names)}
        save_network(
            final / "network.pt", X[best], self.arch, d.n_obs, d.n_act, cfg.domain, cfg.seed, evo.generation, result
        )
        front_X, front_scores = evo.pareto_front(d)
        names = np.array(d.obj_names)
        checkpoint.savez_atomic(final / "population.npz", "final population", X=X, scores=scores, objectives=names)
        checkpoint.savez_atomic(final / "pareto.npz", "Pareto front", X=front_X, scores=front_scores, objectives=names)
        validation = self._validate(X[best], evaluator)
        recheck = self._recheck(evaluator) if self.stop_genome is not None else None
        summary = {
            "domain": d.name,
            "arch": self.arch,
            "seed": cfg.seed,
            "protocol": cfg.protocol.value,
            "sampling": cfg.tasks.sampling.value,
            "n_params": self.n_params,
            "operators": evo.operators(),  # the SBX and mutation settings the run's pymoo objects held
            "generations": evo.generation,
            "rule_met": stop_at is not None,
            "rule_met_at": stop_at,
            "stopped_by_rule": stop_at is not None and cfg.stop_early,
            "stop_early": bool(cfg.stop_early),  # False: the rule was off, the run's result is its budget's
            "final": result,
            "final_scores_are": _scores_are(cfg),
            "final_is_safe": bool(d.safe(scores[best : best + 1])[0]),
            "final_chosen_by": d.cfg.selection.value,  # one individual: not each objective's best of the progress lines
            "validation": validation,
            "rule_recheck": recheck,
            "wall_time_s": float(sum(h["time/generation_s"] for h in history)),
            "env_steps": int(sum(h["time/env_steps"] for h in history)),
            "code": code_version(),
        }
        checkpoint.write_text_atomic(final / "summary.json", json.dumps(summary, indent=2), what="run summary")
        write_curve(final / "curve.csv", history)
        board.hparams(
            {
                "domain": d.name,
                "arch": self.arch,
                "seed": cfg.seed,
                "protocol": cfg.protocol.value,
                "sampling": cfg.tasks.sampling.value,
            },
            {
                **{f"final/{k}": v for k, v in result.items()},
                **{f"validation/{k}": v["mean"] for k, v in validation["scores"].items()},
            },
        )
        return summary

    def _recheck(self, evaluator: Evaluator) -> dict[str, Any]:
        """The luck of the rule: the individual that met it, played on ``RECHECK_SETS`` fresh generations' worth
        of training episodes (each drawn as a generation's are, from a stream of the run's seed no generation
        uses); on how many of them its means meet the rule again."""
        d, cfg = self.domain, self.cfg
        sets = []
        for k in range(RECHECK_SETS):
            tasks = d.training_tasks(streams.rng(streams.recheck(cfg.seed, k)), cfg.tasks.sampling)
            means = d.scores(evaluator.evaluate(self.arch, self.stop_genome[None], tasks), 1)[0]
            sets.append(
                {"scores": dict(zip(d.obj_names, map(float, means))), "meets_stop": bool(d.meets_stop(means[None])[0])}
            )
        met = sum(s["meets_stop"] for s in sets)
        return {
            "sets": RECHECK_SETS,
            "met": met,
            "share": met / RECHECK_SETS,
            "seed_stream": [cfg.seed, streams.RECHECK],
            "per_set": sets,
        }

    def _validate(self, genome: np.ndarray, evaluator: Evaluator) -> dict[str, Any]:
        return validate(
            self.domain,
            evaluator,
            self.arch,
            genome[None],
            self.cfg.seed,
            self.cfg.validation_episodes,
            self.cfg.tasks.sampling,
        )


def _scores_are(cfg: TrainConfig) -> str:
    if cfg.protocol.value == "paper":
        return "means over the episodes each individual was evaluated on when born (paper protocol)"
    return "means over the last generation's episodes, parents replayed (fair protocol)"


class _Progress:
    """A progress bar on a terminal; a plain line every ``log.print_every`` generations when output is a file."""

    def __init__(self, cfg: TrainConfig, start: int, label: str):
        self.total, self.every, self.label, self.start = cfg.evolution.generations, cfg.log.print_every, label, start
        self.bar = None
        self.lines = cfg.log.progress and not sys.stderr.isatty()
        if cfg.log.progress and sys.stderr.isatty():
            self.bar = tqdm(total=self.total, initial=start, desc=label, unit="gen", dynamic_ncols=True)

    def update(self, stats: dict) -> None:
        best = {
            k.split("/")[1]: round(v, 3) for k, v in stats.items() if k.startswith("train/") and k.endswith("_best")
        }
        if self.bar is not None:
            self.bar.set_postfix(best)
            self.bar.update(1)
        elif self.lines and (stats["generation"] % self.every == 0 or stats["generation"] + 1 == self.total):
            text = ", ".join(f"{k} {v}" for k, v in best.items())
            print(
                f"{self.label} generation {stats['generation'] + 1}/{self.total}: {text} "
                f"({stats['time/generation_s']:.2f} s)",
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


HISTORY_KEYS = ("time/generation_s", "time/env_steps")  # what the summary adds up from a checkpoint's history


def _checked_history(history: Any, generations: int) -> list[dict[str, Any]]:
    """A checkpoint's per-generation history, refused (ValueError) unless it is one mapping per generation, each
    with finite counts for the keys the summary reads and no value other than a number, a string or null."""
    if not isinstance(history, list) or len(history) != generations:
        raise ValueError(f"history is not a list of its {generations} generations")
    for i, h in enumerate(history):
        if not isinstance(h, dict) or any(k not in h for k in HISTORY_KEYS):
            raise ValueError(f"history[{i}] is not a generation's record (with {', '.join(HISTORY_KEYS)})")
        for k, v in h.items():
            number = isinstance(v, (int, float)) and not isinstance(v, bool)
            if not isinstance(k, str) or not (number or isinstance(v, str) or v is None):
                raise ValueError(f"history[{i}][{str(k)[:40]!r}] = {str(v)[:40]} is not a number")
            if k in HISTORY_KEYS and not (math.isfinite(v) and v >= 0):
                raise ValueError(f"history[{i}][{k!r}] = {v} is not a finite count")
    return list(history)
