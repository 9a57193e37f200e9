"""One training run: generations, logs, tables, checkpoints, resume, the final network and its validation."""

from __future__ import annotations

import io
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cskill import checkpoint, streams
from cskill.checks import check_train, resolve_train
from cskill.config import ConfigError, EvaluatorKind, TrainConfig, free_on_resume, plain
from cskill.dashboard import Dashboard, pareto_figure
from cskill.domain import Domain
from cskill.evaluation import Evaluator, EvaluatorError, Genomes, make_evaluator
from cskill.evolution import Evolution, Generation, ReplayError
from cskill.limits import evolution_size_errors
from cskill.metrics import generation_stats
from cskill.network_file import save_network
from cskill.networks import count_params
from cskill.run import Progress, RunSkeleton, code_version, flatten, validate
from cskill.summary import EVOLUTION, RunSummary
from cskill.writer import Writer

RECHECK_SETS = 5


def is_free(key: str) -> bool:
    """True for a setting that may change between a checkpoint and its resumption: one the schema marks as
    changing no result (how long the run goes on, where it is evaluated, what it logs) or one a training run
    never reads (:func:`cskill.config.free_on_resume`)."""
    return free_on_resume(TrainConfig, "train", key)


class Trainer(RunSkeleton):
    """``Trainer(cfg, run_dir).run()``: evolves, or resumes from ``run_dir/checkpoint.npz``.

    The config is checked and the checkpoint read before anything is written; the run
    directory is then locked (one writer) for the whole run (:class:`cskill.run.RunSkeleton`).
    """

    unit = "generation"
    stops_on = (KeyboardInterrupt, EvaluatorError)
    temp_folders = (".", "tables", "final")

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
        self.seed = cfg.seed
        self.arch = cfg.arch.value
        self.label = f"{self.domain.name}/{self.arch}/seed{cfg.seed}"
        self.n_params = count_params(self.arch, self.domain.n_obs, self.domain.n_act)
        per_individual = self.domain.training_tasks(np.random.default_rng(0)).n_episodes  # one generation's tasks
        too_big = evolution_size_errors(cfg.evolution.population, self.n_params, per_individual)
        if too_big:  # before anything is allocated or written
            raise ConfigError("invalid settings:\n  " + too_big[0])
        self.ckpt = self.run_dir / "checkpoint.npz"

    # ------------------------------------------------------------ checkpoint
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

    # ------------------------------------------------------------------ run
    def _resuming(self, state: dict[str, Any] | None) -> str | None:
        proto = f"protocol {self.cfg.protocol.value}"
        return f"{proto}, resuming at generation {state['evolution'].generation}" if state else f"{proto}, new run"

    def _start(self, state: dict[str, Any] | None) -> None:
        cfg = self.cfg
        (self.run_dir / "tables").mkdir(parents=True, exist_ok=True)
        if state is None:
            self.evo, self.history, self.stop_at = Evolution(cfg.evolution, self.n_params, cfg.seed), [], None
            self.stop_genome = None
        else:
            self.evo, self.history, self.stop_at = state["evolution"], state["history"], state["stop_generation"]
            self.stop_genome = state.get("stop_genome")
        self.board = Dashboard(self.run_dir / "tb", purge_step=self.evo.generation if state else None)
        if state is None:
            self.board.text("config", "```\n" + yaml.safe_dump(self.plain, sort_keys=False) + "\n```")
            self.board.text("protocol", f"protocol={cfg.protocol.value}, tasks.sampling={cfg.tasks.sampling.value}")
        self.evaluator = make_evaluator(self.domain, cfg.workers, cfg.evaluator)
        self.remote = cfg.evaluator.kind is EvaluatorKind.ray  # a cluster may vanish with the process: save each
        self.saved_at = len(self.history)
        self.writer = Writer()  # tables, TensorBoard and checkpoints written while the next generation is evaluated

    def _progress(self) -> Progress:
        cfg = self.cfg
        return Progress(
            self.label, cfg.evolution.generations, self.evo.generation, self.unit, cfg.log.progress, cfg.log.print_every
        )

    def _stopped(self) -> bool:
        return self.stop_at is not None and self.cfg.stop_early

    def _done(self) -> bool:
        return self.evo.generation >= self.cfg.evolution.generations or self._stopped()

    def _round(self) -> tuple[int, dict[str, float]]:
        gen, stats = self._generation(self.evo, self.evaluator, self.board, self.writer)
        if self.stop_at is None and self.domain.meets_stop(gen.evaluated).any():
            met = np.flatnonzero(self.domain.meets_stop(gen.evaluated))
            self.stop_genome = gen.genomes[met[0]].copy()  # the first individual that met it
            self.stop_at = gen.index
        self.history.append(stats)  # the generation is finished once it is in the history
        self._last = stats
        best = {k.split("/")[1]: v for k, v in stats.items() if k.startswith("train/") and k.endswith("_best")}
        return gen.index + 1, best

    def _report(self, progress: Progress, position: int, scores: dict[str, float]) -> None:
        progress.update(position, scores, note=f" ({self._last['time/generation_s']:.2f} s)")

    def _save_due(self) -> bool:
        g = self.evo.generation
        return (
            self._stopped()
            or g % self.cfg.log.checkpoint_every == 0
            or self.remote
            or g == self.cfg.evolution.generations
        )

    def _save(self) -> None:
        self.writer.submit(checkpoint.write_atomic, self.ckpt, self._state(self.evo, self.history, self.stop_at))
        self.saved_at = len(self.history)

    def _drain(self) -> None:
        self.writer.flush()

    def _keep(self, err: BaseException) -> str:
        self.writer.flush()  # every finished generation's files, in order, before the checkpoint below
        if self.saved_at != len(self.history):  # keep every finished generation; never a half-done one
            checkpoint.write_atomic(self.ckpt, self._state(self.evo, self.history, self.stop_at))
        what = "interrupted" if isinstance(err, KeyboardInterrupt) else f"evaluation failed: {err}"
        kept = (
            f"checkpoint of generation {len(self.history)} in {self.ckpt}; {self.resume_hint}"
            if self.history
            else "no generation had finished, so there is no checkpoint; the same command starts afresh"
        )
        return f"{what}: {kept}"

    def _close(self, interrupted: bool) -> None:
        try:
            self.writer.close()
        finally:
            try:
                self.evaluator.close(force=interrupted)
            finally:
                self.board.close()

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
    def _finish(self) -> tuple[RunSummary, list[dict]]:
        cfg, d, evo, history, stop_at = self.cfg, self.domain, self.evo, self.history, self.stop_at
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
        validation = self._validate(X[best], self.evaluator)
        recheck = self._recheck(self.evaluator) if self.stop_genome is not None else None
        summary = RunSummary(
            kind=EVOLUTION,
            domain=d.name,
            arch=self.arch,
            seed=cfg.seed,
            protocol=cfg.protocol.value,
            sampling=cfg.tasks.sampling.value,
            n_params=self.n_params,
            operators=evo.operators(),
            generations=evo.generation,
            rule_met=stop_at is not None,
            rule_met_at=stop_at,
            stopped_by_rule=stop_at is not None and cfg.stop_early,
            stop_early=bool(cfg.stop_early),
            final=result,
            final_scores_are=_scores_are(cfg),
            final_is_safe=bool(d.safe(scores[best : best + 1])[0]),
            final_chosen_by=d.cfg.selection.value,  # one individual: not each objective's best of the progress lines
            validation=validation,
            rule_recheck=recheck,
            wall_time_s=float(sum(h["time/generation_s"] for h in history)),
            env_steps=int(sum(h["time/env_steps"] for h in history)),
            code=code_version(),
        )
        self.board.hparams(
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
        return summary, history

    def _recheck(self, evaluator: Evaluator) -> dict[str, Any]:
        """The luck of the rule: the individual that met it, played on ``RECHECK_SETS`` fresh generations' worth
        of training episodes (each drawn as a generation's are, from a stream of the run's seed no generation
        uses); on how many of them its means meet the rule again."""
        d, cfg = self.domain, self.cfg
        sets = []
        for k in range(RECHECK_SETS):
            tasks = d.training_tasks(streams.rng(streams.recheck(cfg.seed, k)), cfg.tasks.sampling)
            means = d.scores(evaluator.evaluate(Genomes(self.arch, self.stop_genome[None]), tasks), 1)[0]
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
            Genomes(self.arch, genome[None]),
            self.cfg.seed,
            self.cfg.validation_episodes,
            self.cfg.tasks.sampling,
        )


def _scores_are(cfg: TrainConfig) -> str:
    if cfg.protocol.value == "paper":
        return "means over the episodes each individual was evaluated on when born (paper protocol)"
    return "means over the last generation's episodes, parents replayed (fair protocol)"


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
