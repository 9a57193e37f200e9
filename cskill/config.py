"""Typed Hydra schemas: a misspelt key or a wrong type is refused with its name."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

@dataclass
class ParameterConfig:
    """A physical parameter: nominal value, training and generalization ranges, grid steps."""

    nominal: float = MISSING
    train: List[float] = MISSING  # [low, high]
    general: List[float] = MISSING  # [low, high]
    grid_steps: int = 10

@dataclass
class ObjectiveConfig:
    """One objective: where its per-episode value comes from and its sense."""

    name: str = MISSING
    source: str = MISSING  # "return", "length" or "info:KEY" (the final info's value)
    sense: str = MISSING  # "min" or "max"
    hv_ref: float = MISSING  # hypervolume reference value (worst value that still counts)

@dataclass
class RuleConfig:
    """objective OP value, e.g. hits <= 0.01, on an individual's mean scores."""

    objective: str = MISSING
    op: str = MISSING  # "<=", ">=", "<", ">"
    value: float = MISSING

@dataclass
class DomainConfig:
    """Everything about a domain as data (see conf/domain/*.yaml)."""

    name: str = MISSING
    env_id: str = MISSING
    env_kwargs: Dict[str, Any] = field(default_factory=dict)
    obs_size: int = MISSING
    n_actions: int = MISSING
    action: str = MISSING  # "threshold" (MultiBinary), "argmax" (Discrete), "tanh" (Box)
    action_labels: List[str] = field(default_factory=list)  # names of the outputs / discrete actions
    parameters: Dict[str, ParameterConfig] = MISSING
    objectives: List[ObjectiveConfig] = MISSING  # [f0 safety, f1 performance]
    episodes_per_task: int = 5
    max_steps: int = 1000  # longest possible episode, a bound for the rollout loop
    general_episodes: int = 3  # episodes per generalization grid point
    stop: List[RuleConfig] = field(default_factory=list)  # all must hold for one individual
    safety: List[RuleConfig] = field(default_factory=list)
    selection: str = "best_performance_among_safe"  # or "nearest_origin"
    behaviour_task: Dict[str, float] = field(default_factory=dict)

@dataclass
class ArchConfig:
    """Which network: cs, c, s or s_large."""

    name: str = MISSING

@dataclass
class EvolutionConfig:
    """NSGA-II settings (defaults: the authors' published settings)."""

    population: int = 96
    generations: int = 2500
    crossover_prob: float = 0.9
    crossover_eta: float = 20.0
    crossover_prob_var: float = 0.5
    mutation_eta: float = 20.0
    gene_bound: float = 5.0
    init_std: float = 1.0
    reevaluate_parents: bool = True

@dataclass
class LogConfig:
    """What is written and how often."""

    checkpoint_every: int = 5
    pareto_image_every: int = 25
    tables_every: int = 1
    progress: bool = True

@dataclass
class TrainConfig:
    """`python train.py +domain=NAME [arch=cs] [seed=0] [evolution.*=...]`."""

    domain: DomainConfig = MISSING
    arch: ArchConfig = MISSING
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    log: LogConfig = field(default_factory=LogConfig)
    seed: int = 0
    workers: int = 0  # evaluation processes; 0 = one per core; 1 = in this process
    stop_early: bool = True

@dataclass
class StudyConfig:
    """`python generalize.py runs=[DIR,...]` (globs allowed); the domain comes from the runs or +domain=."""

    runs: Any = MISSING  # a list of run directories, or one glob pattern
    domain: Optional[DomainConfig] = None  # default: the domain the runs were trained on
    out: str = MISSING
    seed: int = 12345  # seeds of the test episodes: every network meets the same ones
    workers: int = 0  # processes (0 = one per core)
    grid_steps: Optional[int] = None  # override the domain's steps per axis (e.g. 3 for a quick look)
    episodes: Optional[int] = None  # override the domain's episodes per grid point
    behaviour: bool = True  # behaviour analysis when the domain has a behaviour_task
    animate: bool = True  # GIF of each network on the behaviour task
    progress: bool = True


def register() -> None:
    """Register the schemas in Hydra's ConfigStore."""
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="study_schema", node=StudyConfig)
    cs.store(group="domain", name="schema", node=DomainConfig)
    cs.store(group="arch", name="schema", node=ArchConfig)

def available(group: str, conf_dir: str | Path) -> list[str]:
    """Names of the YAML files of a config group."""
    return sorted(p.stem for p in (Path(conf_dir) / group).glob("*.yaml"))



CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def load_domain_cfg(name: str) -> dict:
    """A domain's YAML (conf/domain/NAME.yaml) as a plain dict, without Hydra."""
    import yaml

    path = CONF_DIR / "domain" / f"{name}.yaml"
    if not path.exists():
        raise ValueError(f"unknown domain {name!r}; available: {available('domain', CONF_DIR)}")
    cfg = yaml.safe_load(path.read_text())
    cfg.pop("defaults", None)
    cfg.setdefault("env_kwargs", {})
    return cfg
