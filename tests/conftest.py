"""Shared fixtures: the domains as typed configs; test tiers (``-m "not e2e"`` skips the subprocess runs)."""

import pytest
import torch

from cskill.config import load_domain

torch.set_num_threads(1)


def pytest_configure(config):
    config.addinivalue_line("markers", "e2e: end-to-end runs of train.py / generalize.py in subprocesses (slow)")


@pytest.fixture(scope="session")
def fb_domain():
    from cskill.domain import Domain

    return Domain(load_domain("fb"))


@pytest.fixture(scope="session")
def ll_domain():
    from cskill.domain import Domain

    return Domain(load_domain("ll"))
