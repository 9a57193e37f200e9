"""Shared fixtures: the domains as typed configs; test tiers (``-m "not e2e"`` skips the subprocess runs)."""

import os

os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # Ray clusters of the suite bind to loopback only

import pytest  # noqa: E402
import torch  # noqa: E402

from cskill.config import load_domain  # noqa: E402

torch.set_num_threads(1)


def pytest_configure(config):
    config.addinivalue_line("markers", "e2e: end-to-end runs of train.py / generalize.py in subprocesses (slow)")


def pytest_collection_modifyitems(config, items):
    """With ``-n`` (pytest-xdist, ``--dist loadgroup``): the Ray and launcher tests share one worker, one after
    the other (their clusters are the machine's); every other file may run beside them."""
    for item in items:
        if item.get_closest_marker("cluster") is not None:
            item.add_marker(pytest.mark.xdist_group("cluster"))


@pytest.fixture(scope="session")
def fb_domain():
    from cskill.domain import Domain

    return Domain(load_domain("fb"))


@pytest.fixture(scope="session")
def ll_domain():
    from cskill.domain import Domain

    return Domain(load_domain("ll"))
