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

from cskill.checkpoint import CheckpointError
from cskill.config import available, register

CONF = str(Path(__file__).resolve().parent / "conf")
register()


def _no_domain() -> None:
    domains = ", ".join(available("domain", CONF))
    sys.exit(f"No domain chosen. Available domains: {domains}.\n"
             f"Pick one with +domain=NAME, e.g.:  python train.py +domain=fb")


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> dict:
    if OmegaConf.is_missing(cfg, "domain"):
        _no_domain()
    from cskill.trainer import Trainer

    plain = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = Trainer(plain, run_dir).run()
    except CheckpointError as err:
        sys.exit(f"error: {err}")
    except KeyboardInterrupt:
        sys.exit(130)
    print(f"final network: {run_dir / 'final' / 'network.pt'}  scores {summary['final']}")
    print("TensorBoard:   tensorboard --logdir runs   (then open http://localhost:6006)")
    return summary


def _has_domain(argv: list[str]) -> bool:
    """True when the command line picks a domain (or only asks Hydra for help)."""
    return any(a.lstrip("+~").startswith("domain=") or a in ("--help", "-h", "--hydra-help", "--info")
               for a in argv)


if __name__ == "__main__":
    if not _has_domain(sys.argv[1:]):
        _no_domain()
    main()
