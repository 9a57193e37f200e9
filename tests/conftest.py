"""Shared fixtures: the domain configs as plain dicts."""

import pytest
import torch

from cskill.config import load_domain_cfg as domain_cfg

torch.set_num_threads(1)


@pytest.fixture
def fb_domain():
    from cskill.domain import Domain

    return Domain(domain_cfg("fb"))
