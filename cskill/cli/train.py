"""Evolve Context+Skill networks: ``python train.py +domain=fb [arch=cs] [seed=0]``.

Examples:
    python train.py +domain=fb
    python train.py +domain=fb arch=s seed=3 evolution.generations=50 evolution.population=48
    python train.py -m +domain=fb arch=cs,c,s seed=0,1,2,3,4,5      # a seed sweep
Run again with the same ``hydra.run.dir=...`` to resume from its checkpoint.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from cskill.checks import command_line_keys
from cskill.cli import launch, no_domain, resume_hint
from cskill.config import CONF_DIR, register

register()


def _hydra_files() -> dict[str, str]:
    """What Hydra would have written to .hydra/ (train.py writes it once the run directory is its own)."""
    hc = HydraConfig.get()
    return {"hydra.yaml": OmegaConf.to_yaml(hc), "overrides.yaml": OmegaConf.to_yaml(list(hc.overrides.task))}


def _fail(message: str, run_dir: Path) -> None:
    """Exit with a message; a run directory Hydra just made and nobody used is removed again."""
    if run_dir.is_dir() and not any(run_dir.iterdir()):
        run_dir.rmdir()
    sys.exit(f"error: {message}")


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="train")
def main(cfg: DictConfig) -> dict:
    if OmegaConf.is_missing(cfg, "domain"):
        no_domain("train.py")
    from cskill.checkpoint import CheckpointError
    from cskill.config import ConfigError
    from cskill.evaluation import EvaluatorError
    from cskill.run import RunDirBusy
    from cskill.trainer import Trainer
    from cskill.trust import SymlinkInRunDir

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    files = {"config.yaml": OmegaConf.to_yaml(cfg, resolve=True), **_hydra_files()}
    try:
        given = command_line_keys(list(HydraConfig.get().overrides.task))  # these win over the domain's own
        trainer = Trainer(OmegaConf.to_object(cfg), run_dir, files, given)
        trainer.resume_hint = resume_hint()
        summary = trainer.run()
    except (ConfigError, CheckpointError, RunDirBusy, SymlinkInRunDir, EvaluatorError) as err:
        _fail(str(err), run_dir)
    except KeyboardInterrupt:
        sys.exit(130)
    rule = summary.rule if summary.rule_met else "not met"
    print(f"final network: {run_dir / 'final' / 'network.pt'}  scores {summary.final}  (stopping rule {rule})")
    print(f"  {selection_note(str(getattr(cfg.domain.selection, 'value', cfg.domain.selection)))}")
    asked, got = cfg.validation_episodes, summary.validation["episodes"]
    print(
        f"validation on {got} fresh episodes"
        + (f" ({asked} asked, rounded up to whole task sets)" if got != asked else "")
        + ": "
        + ", ".join(f"{k} {v['mean']:.3f}" for k, v in summary.validation["scores"].items())
    )
    print(f"TensorBoard:   tensorboard --logdir {run_dir}   (then open http://localhost:6006)")
    return summary


SELECTIONS = {
    "best_performance_among_safe": "the best in performance among the individuals that meet its safety rule "
    "(the safest one when none does)",
    "nearest_origin": "the individual nearest the ideal point of the two normalized objectives",
    "weighted_squares": "the individual with the smallest weighted sum of squared objectives",
}


def selection_note(selection: str) -> str:
    """Why the final network's scores are not the progress lines' best: the domain's choice of one individual."""
    return (
        f"(the domain's final choice: {SELECTIONS.get(selection, selection)}; the progress lines' two best "
        "columns are each objective's best over the population, often two other individuals)"
    )


def entry() -> None:
    """The command's entry point (also the console script)."""
    from cskill.config import TrainConfig

    launch(main, "train.py", TrainConfig)


if __name__ == "__main__":
    entry()
