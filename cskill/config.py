"""Typed configuration: Hydra structured schemas, enums for every choice, and value checks.

A misspelt key or a wrong type is refused by Hydra with its name; a value outside
what it may be (``evolution.population=-4``) is refused by :func:`check_train`
before any work or file is made. The typed objects travel past ``train.py``:
the trainer, the evolution and the study read attributes, not string keys.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

CONF_DIR = Path(__file__).resolve().parent / "conf"  # conf/ ships inside the package (a link in a checkout)


class ConfigError(ValueError):
    """A setting with a value it may not have; the message names the key, the value and what is allowed."""


# ------------------------------------------------------- what may change on resume
# A field's metadata says who reads it, so that a resumed run knows which settings may differ from its
# checkpoint's: FREE_ON_RESUME for a setting that changes no result (how long a run goes on, where it runs, what
# it logs), read_by(...) for a domain block only some commands read (a study's settings, the other trainer's).
FREE_ON_RESUME = {"on_resume": "free"}


def read_by(*commands: str) -> dict[str, frozenset[str]]:
    """Field metadata: only these commands (``train``, ``baseline``, ``study``) read the setting."""
    return {"read_by": frozenset(commands)}


READ_BY_STUDY = read_by("study")


def _marked(meta: dict, default: Any = dataclasses.MISSING, factory: Any = dataclasses.MISSING) -> Any:
    return field(default=default, default_factory=factory, metadata=meta)


def _free(default: Any = dataclasses.MISSING, factory: Any = dataclasses.MISSING) -> Any:
    """A field that may change on resume (FREE_ON_RESUME)."""
    return _marked(FREE_ON_RESUME, default, factory)


def _study(default: Any = dataclasses.MISSING, factory: Any = dataclasses.MISSING) -> Any:
    """A domain field only the study reads."""
    return _marked(READ_BY_STUDY, default, factory)


def free_on_resume(schema: type, command: str, key: str) -> bool:
    """True when the dotted ``key`` of a ``schema`` config (e.g. ``evolution.generations``) may differ between a
    ``command``'s checkpoint and its resumption: the key, or a block it is in, is marked FREE_ON_RESUME, or only
    other commands read it. An unknown key is not free."""
    import typing

    node: Any = schema
    parts = key.split(".")
    i = 0
    while i < len(parts):
        if not (isinstance(node, type) and dataclasses.is_dataclass(node)):
            return False
        fields = {f.name: f for f in dataclasses.fields(node)}
        if parts[i] not in fields:
            return False
        meta = fields[parts[i]].metadata
        if meta.get("on_resume") == "free" or command not in meta.get("read_by", (command,)):
            return True
        node = typing.get_type_hints(node)[parts[i]]
        if typing.get_origin(node) is typing.Union:  # Optional[X]
            node = next(a for a in typing.get_args(node) if a is not type(None))
        if typing.get_origin(node) is dict:  # Dict[str, X]: the next part is a key of the mapping
            node, i = typing.get_args(node)[1], i + 1
        i += 1
    return False


class Choice(Enum):
    """An enum whose text is its value (so ``${arch}`` in a path reads ``cs``, not ``Arch.cs``)."""

    def __str__(self) -> str:
        return str(self.value)


class Sense(Choice):
    """Whether an objective is minimised or maximised (its natural sense)."""

    min = "min"
    max = "max"


Op = Choice("Op", {"<=": "<=", ">=": ">=", "<": "<", ">": ">"})
Op.__doc__ = "Comparison of a rule: objective OP value."


class Selection(Choice):
    """How the final network is picked from the last population."""

    best_performance_among_safe = "best_performance_among_safe"
    nearest_origin = "nearest_origin"
    weighted_squares = "weighted_squares"  # argmin sum_j w_j f_j^2 on raw minimised values (selection_weights)


class MemoryReset(Choice):
    """When the context memory is zeroed: at each task's start (the paper) or at each episode's."""

    task = "task"
    episode = "episode"


class Arch(Choice):
    """Network architectures: Context+Skill, Context only, Skill only, Skill only with about CS's size."""

    cs = "cs"
    c = "c"
    s = "s"
    s_large = "s_large"


class Protocol(Choice):
    """``paper``: only offspring are evaluated, parents keep their scores; ``fair``: parents replayed too."""

    paper = "paper"
    fair = "fair"


class Sampling(Choice):
    """``per_episode``: a fresh parameter value per episode (the paper); ``per_task``: one per task."""

    per_episode = "per_episode"
    per_task = "per_task"


class EvaluatorKind(Choice):
    """Where rollouts run: ``auto`` (``workers`` decides: 1 = in-process, else processes), or one named."""

    auto = "auto"
    local = "local"
    process = "process"
    ray = "ray"


@dataclass
class EvaluatorConfig:
    """``evaluator=auto|local|process|ray`` (conf/evaluator/); the Ray settings matter only for ``ray``."""

    kind: EvaluatorKind = EvaluatorKind.auto
    address: Optional[str] = None  # None: start a local Ray cluster; "auto" or "ray://host:port": join one
    num_actors: Optional[int] = None  # default: the CPUs the cluster reports / cpus_per_actor
    cpus_per_actor: float = 1.0  # CPUs each Ray actor reserves
    # the same value as cskill.evaluation.evaluators.RECYCLE_AFTER (a test binds the two)
    recycle_after: int = 500  # evaluations after which the workers are replaced by fresh ones (0: never); bounds memory
    # the compiled rollout loop (network and physics between episode ends in one compiled loop) where the domain
    # offers it (an env with a compiled step): the same numbers, several times faster; false plays step by step
    compiled_loop: bool = True


@dataclass
class ParameterConfig:
    """A physical parameter's ranges (its nominal value and physical bounds come from the env)."""

    train: List[float] = MISSING  # [low, high]
    general: List[float] = _study(MISSING)  # [low, high]
    grid_steps: int = _study(10)
    # [low, high], its physically meaningful range, for an env that does not declare its parameters: the parameter
    # is then an attribute of the unwrapped env, set per episode (envs.physics.AttributeParameters); nominal = the
    # attribute's value when the env is made. An env that declares them (parameter_specs) gives its own bounds.
    bounds: Optional[List[float]] = None
    attribute: Optional[str] = None  # with bounds: the env's attribute this parameter sets (default: its name)


@dataclass
class ObjectiveConfig:
    """One objective: where its per-episode value comes from and its sense."""

    name: str = MISSING
    source: str = MISSING  # "return", "length" or "info:KEY" (the episode's final info)
    sense: Sense = MISSING
    hv_ref: float = MISSING  # hypervolume reference value (worst value that still counts)


@dataclass
class MetricConfig:
    """An extra per-episode column of the tables (not optimised), e.g. a part of an objective."""

    name: str = MISSING
    source: str = MISSING  # as ObjectiveConfig.source


@dataclass
class RuleConfig:
    """objective OP value, e.g. hits <= 0.01, on an individual's mean scores."""

    objective: str = MISSING
    op: Op = MISSING
    value: float = MISSING


@dataclass
class BehaviourConfig:
    """The behaviour analysis: its task, and which info keys hold positions and obstacles (if any)."""

    task: Dict[str, float] = field(default_factory=dict)
    position_key: Optional[str] = None  # info[KEY] each step: (x, y)
    obstacles_key: Optional[str] = None  # reset info[KEY]: rectangles (x0, y0, x1, y1)
    y_down: bool = False  # screen coordinates (y grows downwards)


@dataclass
class DomainConfig:
    """Everything about a domain as data (see conf/domain/*.yaml); the env supplies spaces and nominal values."""

    name: str = MISSING
    env_id: str = MISSING
    env_kwargs: Dict[str, Any] = field(default_factory=dict)
    action_labels: List[str] = _study(factory=list)  # names of the outputs / discrete actions
    parameters: Dict[str, ParameterConfig] = MISSING
    objectives: List[ObjectiveConfig] = MISSING  # [f0 safety, f1 performance]
    metrics: List[MetricConfig] = _study(factory=list)
    episodes_per_task: int = 5
    tasks_per_parameter: int = 1  # training tasks per parameter and generation (each varies it alone)
    # Each drawn episode is played once per value of these reset options (e.g. {track: [A, A_rev]}), with the
    # same physics and seed; the individual's score per drawn episode is the SUM over its plays (the paper's
    # two-track costs). Lists are zipped; empty: one play per episode.
    episode_variants: Dict[str, List[str]] = field(default_factory=dict)
    memory_reset: MemoryReset = MemoryReset.task
    general_episodes: int = _study(3)  # episodes per generalization grid point
    # The study is run once per entry, with these reset options (e.g. {A: {track: A}, B: {track: B}}).
    study_variants: Dict[str, Dict[str, str]] = _study(factory=dict)
    stop: List[RuleConfig] = field(default_factory=list)  # all must hold for one individual
    safety: List[RuleConfig] = field(default_factory=list)
    # The study's feasible part of the grid: the points where the planner's mean scores meet this rule (default:
    # the safety rule), e.g. driving's "the planner reaches the target"
    feasible: List[RuleConfig] = _study(factory=list)
    selection: Selection = Selection.best_performance_among_safe
    selection_weights: List[float] = field(default_factory=lambda: [1.0, 1.0])  # for weighted_squares
    # Reference controllers played on the study's episodes: name -> "module:function" (cskill/study/references.py)
    references: Dict[str, str] = _study(factory=dict)
    # the references play only the points of a coarser grid with this many steps per axis (each a point of the
    # study's grid), when playing them everywhere costs too much (a planner that replays its copies)
    reference_grid_steps: Optional[int] = _study(None)
    # The domain's own NSGA-II settings (e.g. the paper's population 48 for driving): they replace the
    # evolution.* values of a run; change them as domain.evolution.KEY=VALUE.
    evolution: Dict[str, Any] = _marked(read_by("train"), factory=dict)
    # The domain's own gradient-RL settings (keys of AlgoConfig, e.g. a shorter discount): they replace the
    # algo.* values of a baseline run; change them as domain.baseline.KEY=VALUE.
    baseline: Dict[str, Any] = _marked(read_by("baseline"), factory=dict)
    behaviour: BehaviourConfig = _study(factory=BehaviourConfig)


@dataclass
class EvolutionConfig:
    """NSGA-II settings (defaults: the authors' published settings)."""

    population: int = 96  # mu, even and >= 4; each generation evaluates mu offspring (and mu parents with fair)
    generations: int = _free(2500)  # the limit; the domain's stopping rule usually ends a run earlier
    crossover_prob: float = 0.9  # SBX on a mating's pair
    crossover_eta: float = 20.0  # SBX distribution index
    crossover_prob_var: float = 0.5  # SBX on each gene; its two children then swapped with prob 0.5 (DEAP's)
    mutation_eta: float = 20.0  # polynomial mutation on every child, per-gene probability 1/n_params
    gene_bound: float = 5.0  # genes live in [-bound, bound]
    init_std: float = 1.0  # initial genes N(0, std), unclipped (the authors')


@dataclass
class TasksConfig:
    """How each generation's training tasks are drawn."""

    sampling: Sampling = Sampling.per_episode  # per_episode: a fresh value per episode (the paper); per_task: one


@dataclass
class LogConfig:
    """What is written and how often (in generations)."""

    checkpoint_every: int = 5  # a checkpoint every this many generations (and on Ctrl-C / SIGTERM)
    pareto_image_every: int = 25  # the population's Pareto plot in TensorBoard
    tables_every: int = 1  # the per-episode table tables/gen_NNNNN.npz
    progress: bool = True  # a progress bar on a terminal; a plain line every print_every generations otherwise
    print_every: int = 10  # a progress line when the output is a file


@dataclass
class TrainConfig:
    """`python train.py +domain=NAME [arch=cs] [protocol=paper] [seed=0] [evolution.*=...]`."""

    domain: DomainConfig = MISSING  # +domain=NAME (conf/domain/NAME.yaml) or +domain=path/to/NAME.yaml
    arch: Arch = Arch.cs  # cs, c, s, or s_large (S with about as many parameters as CS)
    protocol: Protocol = Protocol.paper  # paper: only offspring played, parents keep their scores; fair: replayed
    tasks: TasksConfig = field(default_factory=TasksConfig)
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    log: LogConfig = _free(factory=LogConfig)
    seed: int = 0  # every random draw of the run derives from it
    workers: int = _free(0)  # evaluation processes; 0 = one per core; 1 = in this process
    evaluator: EvaluatorConfig = _free(factory=EvaluatorConfig)
    stop_early: bool = _free(True)  # end the run when the domain's stopping rule is met
    validation_episodes: int = _free(100)  # fresh training-range episodes scoring the final network


class Algo(Choice):
    """A gradient-RL baseline algorithm (stable-baselines3 / sb3-contrib)."""

    ppo = "ppo"  # PPO with an MLP policy (memory only through algo.n_stack stacked frames)
    recurrent_ppo = "recurrent_ppo"  # sb3-contrib RecurrentPPO: an LSTM policy
    ppo_arch = "ppo_arch"  # this package's Context/Skill/Controller as the actor (algo.arch), trained by PPO
    rppo_arch = "rppo_arch"  # the same actor, every architecture by one RecurrentPPO with one critic


@dataclass
class AlgoConfig:
    """One baseline agent: its algorithm and hyperparameters (conf/algo/NAME.yaml)."""

    name: str = MISSING  # its architecture label in a study (e.g. ppo_stack, recurrent_ppo, ppo-cs)
    kind: Algo = MISSING
    arch: str = ""  # ppo_arch only: the evolved architecture its actor is (cs, c, s, s_large)
    n_stack: int = 1  # observations stacked (frame stack); 1 = the current one only
    net_arch: List[int] = field(
        default_factory=lambda: [64, 64]
    )  # actor's and critic's hidden layers (ppo_arch: critic's)
    lstm_hidden_size: int = 32  # recurrent_ppo only
    enable_critic_lstm: bool = False  # recurrent_ppo only: a second LSTM for the value function
    n_steps: int = 1024  # steps per env per update
    batch_size: int = 64
    n_epochs: int = 4
    gamma: float = 0.999
    gae_lambda: float = 0.98
    ent_coef: float = 0.01
    learning_rate: float = 3e-4
    clip_range: float = 0.2
    normalize_reward: bool = True  # SB3's VecNormalize on rewards only (a task's return runs to -1e4 and beyond)


@dataclass
class BaselineConfig:
    """``baseline.py``: a gradient-RL agent trained with domain randomization over the training ranges."""

    domain: DomainConfig = MISSING
    algo: AlgoConfig = MISSING
    arch: Optional[str] = None  # algo=ppo_arch: the architecture of its actor (cs, c, s, s_large; default cs)
    seed: int = 0
    n_envs: int = 8  # envs stepped together (one process)
    total_timesteps: int = _free(3_000_000)  # env steps of training
    check_every: int = _free(50_000)  # env steps between checks of the stopping rule on one generation's tasks
    stop_early: bool = _free(True)  # stop once a check meets the domain's stopping rule
    checkpoint_every: int = _free(100_000)  # env steps between checkpoints
    validation_episodes: int = _free(100)
    progress: bool = _free(True)


@dataclass
class StudyConfig:
    """`python generalize.py runs=[DIR,...]` (globs allowed); the domain comes from the runs or +domain=."""

    runs: Any = MISSING  # a list of run directories, or one glob pattern
    # runs of ablations of the training protocol, by name ({public: [DIR, ...]} or {public: GLOB}): their groups
    # are ARCH@NAME, tested among themselves (the claim) and against the paper protocol's ARCH
    ablations: Any = None
    domain: Optional[DomainConfig] = None  # default: the domain the runs were trained on
    out: str = MISSING  # where the report, stats.json and figures go
    seed: int = 12345  # seeds of the test episodes: every network meets the same ones
    workers: int = 0  # processes (0 = one per core)
    evaluator: EvaluatorConfig = field(default_factory=EvaluatorConfig)
    grid_steps: Optional[int] = None  # override the domain's steps per axis (e.g. 3 for a quick look)
    episodes: Optional[int] = None  # override the domain's episodes per grid point
    include_unfinished: bool = False  # also study runs whose stopping rule was not met (reported apart)
    behaviour: bool = True  # behaviour analysis when the domain has a behaviour task
    animate: bool = True  # GIF of each network on the behaviour task
    progress: bool = True
    bootstrap: int = 10000  # resamples of the seed-level bootstrap intervals
    references: bool = True  # play the domain's reference controllers (planner, heuristic) on the same episodes
    reference_cache: str = "runs/cache/references"  # their results, kept per domain and episode set
    episode_cache: Optional[str] = "runs/cache/episodes"  # each network's episodes once played (resume; null: off)


def register() -> None:
    """Register the schemas in Hydra's ConfigStore (outside the groups, so they are no choices)."""
    if not OmegaConf.has_resolver("cskill.default"):  # ${cskill.default:${key},value}: value where key is null
        OmegaConf.register_new_resolver("cskill.default", lambda value, default: default if value is None else value)
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="study_schema", node=StudyConfig)
    cs.store(name="baseline_schema", node=BaselineConfig)
    cs.store(name="algo_schema", node=AlgoConfig)
    cs.store(name="domain_schema", node=DomainConfig)
    cs.store(name="evaluator_schema", node=EvaluatorConfig)
    for name in extra_domains():  # other packages' domains, and the files a parent process's command line named
        try:
            _store_domain(name)
        except Exception as err:  # noqa: BLE001  (a broken add-on domain must not stop the built-in ones)
            import warnings

            warnings.warn(f"domain {name!r} not loaded: {str(err).splitlines()[0][:200]}", stacklevel=2)


def available(group: str, conf_dir: str | Path = CONF_DIR) -> list[str]:
    """Names of the YAML files of a config group (for ``domain`` in the package's own conf/: with the domains
    other installed packages add and the domain files named on this command line, :func:`extra_domains`)."""
    names = {p.stem for p in (Path(conf_dir) / group).glob("*.yaml")}
    if group == "domain" and Path(conf_dir) == CONF_DIR:
        names |= set(extra_domains())
    return sorted(names)


# ------------------------------------------------------------- domains of users
DOMAIN_ENTRY_POINTS = "cskill.domains"  # NAME = "package:path/in/package.yaml"
DOMAIN_FILES_ENV = "CSKILL_DOMAIN_FILES"  # the domain files a command line named (os.pathsep-separated)


def entry_point_domains() -> dict[str, Any]:
    """Domains other installed packages add: entry points of group ``cskill.domains``, each
    ``NAME = "package:path/in/package.yaml"`` (the package is imported, so it can register its envs with Gymnasium).
    A name the package's own conf/ has is skipped with a warning."""
    import importlib.resources
    import warnings
    from importlib.metadata import entry_points

    own = {p.stem for p in (CONF_DIR / "domain").glob("*.yaml")}
    out: dict[str, Any] = {}
    for ep in entry_points(group=DOMAIN_ENTRY_POINTS):
        package, _, rel = ep.value.partition(":")
        if ep.name in own:
            warnings.warn(f"entry point {DOMAIN_ENTRY_POINTS}:{ep.name} names a built-in domain; skipped", stacklevel=2)
            continue
        if not rel.endswith((".yaml", ".yml")) or ".." in Path(rel).parts or Path(rel).is_absolute():
            warnings.warn(
                f"entry point {DOMAIN_ENTRY_POINTS}:{ep.name} = {ep.value!r} is not "
                "'package:path/in/package.yaml'; skipped",
                stacklevel=2,
            )
            continue
        out[ep.name] = importlib.resources.files(package).joinpath(rel)
    return out


def user_domain_files() -> dict[str, Path]:
    """The domain files named on this command line (``+domain=path/to/NAME.yaml``): NAME -> path."""
    import os

    files = [Path(p) for p in os.environ.get(DOMAIN_FILES_ENV, "").split(os.pathsep) if p]
    return {p.stem: p for p in files}


def extra_domains() -> dict[str, Any]:
    """Domains beyond the package's conf/: installed by other packages, then named on the command line."""
    return {**entry_point_domains(), **user_domain_files()}


def domain_file(arg: str) -> str:
    """``+domain=path/to/NAME.yaml`` on a command line: check the file and make it a domain of this process (and
    of the processes it starts); returns NAME, to be chosen as ``+domain=NAME``.

    Raises:
        ConfigError: a file that does not exist, is not a YAML mapping, whose ``name`` is not its file name, or
            whose name is a built-in domain's (each naming the file).
    """
    import os

    import yaml

    path = Path(arg).expanduser().resolve()
    if path.suffix not in (".yaml", ".yml") or not path.is_file():
        raise ConfigError(
            f"+domain={arg}: no such domain file (a domain is a NAME of {available('domain')} or "
            "the path of a YAML file)"
        )
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"{arg}: not YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{arg}: a domain file is a YAML mapping of settings (see conf/domain/*.yaml)")
    if data.get("name") != path.stem:
        raise ConfigError(f"{arg}: key 'name' must be the file's name {path.stem!r}, got {data.get('name')!r}")
    if path.stem in {p.stem for p in (CONF_DIR / "domain").glob("*.yaml")}:
        raise ConfigError(f"{arg}: {path.stem!r} is a built-in domain's name; rename the file and its 'name'")
    files = [p for p in os.environ.get(DOMAIN_FILES_ENV, "").split(os.pathsep) if p and Path(p).stem != path.stem]
    os.environ[DOMAIN_FILES_ENV] = os.pathsep.join([*files, str(path)])
    _store_domain(path.stem)
    return path.stem


def domain_source(name: str) -> str:
    """Where a domain's settings come from, for messages: its file (the package's conf/domain/NAME.yaml, a user's
    file), or an installed package's entry point."""
    if (CONF_DIR / "domain" / f"{name}.yaml").exists():
        return f"conf/domain/{name}.yaml"
    files = user_domain_files()
    if name in files:
        return str(files[name])
    eps = entry_point_domains()
    return f"{eps[name]} (entry point {DOMAIN_ENTRY_POINTS}:{name})" if name in eps else f"domain {name!r}"


def _store_domain(name: str) -> None:
    """Make a domain beyond conf/ a choice of Hydra's ``domain`` group: its file's settings with its defaults list
    (the domains it extends; the schema when it names none), composed by Hydra as a built-in domain is."""
    data = _domain_file_data(name, extra_domains()[name])
    data.setdefault("defaults", ["/domain_schema@_here_", "_self_"])
    ConfigStore.instance().store(group="domain", name=name, node=OmegaConf.create(data))


def _domain_file_data(name: str, source: Any) -> dict:
    """A domain file's YAML mapping (a one-line ConfigError names the file otherwise)."""
    import yaml

    try:
        data = yaml.safe_load(source.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"domain {name!r}: {source}: {str(err).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"domain {name!r}: {source} is not a YAML mapping of settings")
    return data


# ------------------------------------------------------------------ plain forms
def plain(obj: Any) -> Any:
    """A config object (dataclass, enum, containers) as plain Python: dicts, lists, strings, numbers."""
    if dataclasses.is_dataclass(obj):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Enum):
        return obj.value
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj


def typed(schema: type, data: Any) -> Any:
    """A plain dict (e.g. from a file) checked against a schema and turned into its typed object."""
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), data))


def load_domain(name: str) -> DomainConfig:
    """A domain (conf/domain/NAME.yaml with the domains it extends, or a domain beyond conf/) as a typed config:
    Hydra composes it as a command's ``+domain=NAME`` does. ``name`` is one of :func:`available` domains (a name
    is never a path)."""
    known = available("domain")
    if not isinstance(name, str) or name not in known:
        raise ValueError(f"unknown domain {str(name)[:80]!r}; available: {known}")
    return typed(DomainConfig, _compose_domain(name))


def _compose_domain(name: str) -> dict:
    try:
        return OmegaConf.to_container(compose_conf(None, [f"+domain={name}"]).domain, resolve=True)
    except ConfigError as err:
        raise ConfigError(f"{domain_source(name)}: {err}") from None


def compose_conf(config_name: str | None, overrides: list[str], job_name: str = "cskill"):
    """Hydra's composition of the package's conf/ (``config_name``: a command's config, or None for the
    overrides' groups alone), outside any Hydra app: a caller's own Hydra instance is given back after. Hydra's
    and OmegaConf's errors become a one-line :class:`ConfigError`."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from hydra.initialize import get_gh_backup, restore_gh_from_backup
    from omegaconf.errors import OmegaConfBaseException

    register()  # the schemas and the domains beyond conf/
    callers = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name=job_name):
            return compose(config_name=config_name, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(str(err).splitlines()[0]) from None
    finally:
        restore_gh_from_backup(callers)


ARCH_ALGOS = {"ppo_arch": "ppo", "rppo_arch": "rppo"}  # algos whose actor is an architecture: kind -> group prefix


def load_algo(name: str, conf_dir: str | Path = CONF_DIR, arch: str | None = None) -> AlgoConfig:
    """A baseline agent's YAML (conf/algo/NAME.yaml) as a typed config, without Hydra (``arch``: ppo_arch's
    architecture, as the command line's ``arch=``; default cs)."""
    import yaml

    path = Path(conf_dir) / "algo" / f"{name}.yaml"
    if not path.exists():
        raise ValueError(f"unknown algo {name!r}; available: {available('algo', conf_dir)}")
    data = yaml.safe_load(path.read_text()) or {}
    data.pop("defaults", None)
    prefix = ARCH_ALGOS.get(str(data.get("kind")))
    if prefix is not None:  # what its interpolations give under Hydra
        data["arch"] = arch or "cs"
        data["name"] = f"{prefix}-{data['arch']}"
    elif arch is not None:
        raise ValueError(f"arch={arch} is for algo=rppo_arch or ppo_arch, not {name}")
    return typed(AlgoConfig, data)


# ---------------------------------------------------------------- value checks
