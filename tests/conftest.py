"""Shared fixtures: the domain configs as plain dicts, tiny training settings."""

from pathlib import Path

import pytest
import torch
import yaml

ROOT = Path(__file__).resolve().parent.parent
torch.set_num_threads(1)


def domain_cfg(name: str) -> dict:
    cfg = yaml.safe_load((ROOT / "conf" / "domain" / f"{name}.yaml").read_text())
    cfg.pop("defaults", None)
    cfg.setdefault("env_kwargs", {})
    return cfg


@pytest.fixture
def fb_domain():
    from cskill.domain import Domain

    return Domain(domain_cfg("fb"))
