"""Train a gradient-RL baseline: ``python baseline.py +domain=fb [algo=recurrent_ppo|ppo_stack] [seed=0]``.

Examples:
    python baseline.py +domain=fb algo=recurrent_ppo seed=0
    python baseline.py +domain=ll algo=ppo_stack total_timesteps=2000000
    python baseline.py -m +domain=fb algo=recurrent_ppo,ppo_stack seed=0,1,2     # a sweep
Run again with the same ``hydra.run.dir=...`` to resume from its checkpoint. The study takes the run
directories next to evolved ones: ``python generalize.py runs='[runs/fb/cs/seed0,runs/fb/recurrent_ppo/seed0]'``.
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


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="baseline")
def main(cfg: DictConfig) -> dict:
    if OmegaConf.is_missing(cfg, "domain"):
        no_domain("baseline.py")
    try:
        from cskill.baseline.trainer import BaselineTrainer
    except ImportError as err:
        sys.exit(
            f"error: the baselines need stable-baselines3 and sb3-contrib ({err}); "
            "install them with: pip install -e '.[baseline]'"
        )
    from cskill.checkpoint import CheckpointError
    from cskill.config import ConfigError
    from cskill.run import RunDirBusy
    from cskill.trust import SymlinkInRunDir

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    files = {"hydra.yaml": OmegaConf.to_yaml(hc), "overrides.yaml": OmegaConf.to_yaml(list(hc.overrides.task))}
    try:
        given = command_line_keys(list(HydraConfig.get().overrides.task))  # these win over the domain's own
        trainer = BaselineTrainer(OmegaConf.to_object(cfg), run_dir, files, given)
        trainer.resume_hint = resume_hint()
        summary = trainer.run()
    except (ConfigError, CheckpointError, RunDirBusy, SymlinkInRunDir) as err:
        if run_dir.is_dir() and not any(run_dir.iterdir()):
            run_dir.rmdir()
        sys.exit(f"error: {err}")
    except KeyboardInterrupt:
        sys.exit(130)
    print(f"TensorBoard:   tensorboard --logdir {run_dir}   (then open http://localhost:6006)")
    return summary


BASELINE_LIBRARIES = ("stable_baselines3", "sb3_contrib")


def missing_libraries() -> list[str]:
    """The gradient-RL libraries the baselines need that are not installed."""
    import importlib.util

    return [m for m in BASELINE_LIBRARIES if importlib.util.find_spec(m) is None]


def entry() -> None:
    """The command's entry point (also the console script): refuses at once, before anything is written, when the
    baselines' libraries are missing."""
    missing = missing_libraries()
    if missing and not set(sys.argv[1:]) & {"--help", "-h"}:
        sys.exit(
            f"The baselines need {', '.join(missing)}, which are not installed: pip install 'cskill[baseline]' "
            "(or, in a checkout, make install)"
        )
    from cskill.config import BaselineConfig

    launch(main, "baseline.py", BaselineConfig)


if __name__ == "__main__":
    entry()
