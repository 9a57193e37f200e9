"""Settings: every value outside what it may be is refused with its key, its value and what is allowed."""

import dataclasses

import pytest

from cskill.checks import check_train
from cskill.config import (
    Arch,
    ConfigError,
    EvaluatorConfig,
    EvolutionConfig,
    LogConfig,
    TrainConfig,
    load_domain,
    plain,
    typed,
)


def cfg(**changes):
    evo = {k[4:]: v for k, v in changes.items() if k.startswith("evo_")}
    log = {k[4:]: v for k, v in changes.items() if k.startswith("log_")}
    top = {k: v for k, v in changes.items() if not k.startswith(("evo_", "log_"))}
    return TrainConfig(
        domain=load_domain("fb"),
        evolution=dataclasses.replace(EvolutionConfig(), **evo),
        log=dataclasses.replace(LogConfig(), **log),
        **top,
    )


def test_the_defaults_pass():
    check_train(cfg())


@pytest.mark.parametrize(
    "change,key",
    [
        ({"evo_generations": 0}, "evolution.generations=0"),
        ({"evo_population": -4}, "evolution.population=-4"),
        ({"evo_population": 1}, "evolution.population=1"),
        ({"evo_population": 97}, "evolution.population=97"),
        ({"evo_init_std": -1.0}, "evolution.init_std=-1.0"),
        ({"evo_gene_bound": 0.0}, "evolution.gene_bound=0.0"),
        ({"evo_crossover_prob": 2.0}, "evolution.crossover_prob=2.0"),
        ({"evo_crossover_prob_var": -0.1}, "evolution.crossover_prob_var=-0.1"),
        ({"evo_mutation_eta": -5.0}, "evolution.mutation_eta=-5.0"),
        ({"evo_crossover_eta": float("nan")}, "evolution.crossover_eta=nan"),
        ({"workers": -1}, "workers=-1"),
        ({"evaluator": EvaluatorConfig(recycle_after=-1)}, "evaluator.recycle_after=-1"),
        ({"evaluator": EvaluatorConfig(num_actors=0)}, "evaluator.num_actors=0"),
        ({"validation_episodes": 0}, "validation_episodes=0"),
        ({"log_checkpoint_every": 0}, "log.checkpoint_every=0"),
        ({"log_pareto_image_every": 0}, "log.pareto_image_every=0"),
        ({"log_tables_every": 0}, "log.tables_every=0"),
    ],
)
def test_each_bad_value_is_refused_by_name(change, key):
    with pytest.raises(ConfigError) as err:
        check_train(cfg(**change))
    assert key in str(err.value)


def test_all_problems_are_listed_at_once():
    with pytest.raises(ConfigError) as err:
        check_train(cfg(evo_generations=0, workers=-1))
    assert "evolution.generations=0" in str(err.value) and "workers=-1" in str(err.value)


def test_domain_values_are_checked_too():
    d = load_domain("fb")
    bad = dataclasses.replace(d, episodes_per_task=0, stop=[dataclasses.replace(d.stop[0], objective="hitz")])
    with pytest.raises(ConfigError) as err:
        check_train(TrainConfig(domain=bad))
    assert "domain.episodes_per_task=0" in str(err.value) and "domain.stop.objective='hitz'" in str(err.value)
    drive = load_domain("drive")
    bad = dataclasses.replace(drive, feasible=[dataclasses.replace(drive.feasible[0], objective="target")])
    with pytest.raises(ConfigError, match="domain.feasible.objective='target'"):
        check_train(TrainConfig(domain=bad))


def test_plain_and_typed_round_trip():
    c = cfg(arch=Arch.s_large)
    p = plain(c)
    assert p["arch"] == "s_large" and p["protocol"] == "paper" and p["domain"]["objectives"][0]["sense"] == "min"
    assert p["domain"]["stop"][0]["op"] == "<="
    assert typed(TrainConfig, p) == c


@pytest.mark.parametrize(
    ("config", "overrides"),
    [("train", ["+domain=fb"]), ("generalize", ["runs=[x]"]), ("baseline", ["+domain=fb"])],
)
def test_help_lists_the_settings_people_change_with_their_true_defaults(config, overrides):
    """Each ``KEY (default VALUE): meaning`` line of a command's --help, where VALUE is literal, is the value
    Hydra composes for KEY; the help names no raw YAML dump and points to the configuration page."""
    import re

    import yaml
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from cskill.config import CONF_DIR, register

    register()
    template = yaml.safe_load((CONF_DIR / f"{config}.yaml").read_text())["hydra"]["help"]["template"]
    assert "$CONFIG" not in template and "docs/configuration.md" in template
    lines = re.findall(r"^\s+([a-z_.]+) \((?:default:? ([^)]*)|no default)\): \S", template, flags=re.M)
    assert len(lines) == 10, lines
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name=config, overrides=overrides)
    checked = 0
    for key, default in lines:
        if key.startswith("hydra.") or not default or "the " in default or " " in default or "/" in default:
            continue  # not literal: the domain's, the algo's, a path with the date
        value = OmegaConf.select(cfg, key)
        value = getattr(value, "value", value)
        want = yaml.safe_load(default)
        assert value == want or (key == "algo" and cfg.algo.name == want), f"{config}: {key} is {value}, not {default}"
        checked += 1
    assert checked >= 5
