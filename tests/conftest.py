"""Shared test set-up for every test folder."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

# tests/support/ holds plain helper modules (and hypothesis strategies, which @given needs at
# import time, before any fixture exists). With --import-mode=importlib nothing puts the
# repository root on sys.path, so append it: tests then import them as
# `tests.support.<module>`, the same name mypy resolves from the root.
_REPOSITORY_ROOT = str(Path(__file__).resolve().parents[1])
if _REPOSITORY_ROOT not in sys.path:
    sys.path.append(_REPOSITORY_ROOT)

if TYPE_CHECKING:
    from tests.support.ros_support import Probe, RosDomain


@pytest.fixture
def ros_domain() -> Iterator[RosDomain]:
    """A ROS domain of the test's own, confined to loopback, with an rclpy context in it; the
    node processes started in it are stopped at the end."""
    from tests.support.ros_support import open_domain  # rclpy only for the tests over DDS

    domain = open_domain()
    yield domain
    domain.close()


@pytest.fixture
def probe(ros_domain: RosDomain) -> Iterator[Probe]:
    """The test's node in its domain (see tests.support.ros_support.Probe)."""
    from tests.support.ros_support import Probe

    node = Probe(ros_domain)
    yield node
    node.close()
