"""Shared test set-up for every test folder."""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from collections.abc import Generator, Iterator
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

from tests.support.dds_guard import NO_DDS, UnmarkedDdsError  # noqa: E402 (needs the path)

# A daemon the user started (`fwds daemon start`) would otherwise run the tests' `fwds`
# commands; tests/fwds_bringup/daemon/ start their own and clear this for it.
os.environ["FWDS_NO_DAEMON"] = "1"

if TYPE_CHECKING:
    from tests.support.ros_support import Probe, RosDomain


_SHM_BEFORE: dict[str, object] = {}


def pytest_sessionstart(session: pytest.Session) -> None:
    """What Fast DDS had left in /dev/shm before the tests (see :func:`pytest_sessionfinish`)."""
    from fwds_bringup.dds.shm import leftovers

    _SHM_BEFORE.update(locks={leftover.lock for leftover in leftovers()}, since=time.time())


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """The suite leaves no Fast DDS shared-memory files behind: a dead process's segment or
    port that was not there before it fails the session, named (the runs and the test domains
    remove what their killed processes leave)."""
    from fwds_bringup.dds.env import DOMAIN_IDS
    from fwds_bringup.dds.shm import leftovers, unlocked_ports

    if hasattr(session.config, "workerinput"):  # an xdist worker: the controller checks
        return
    before, since = _SHM_BEFORE.get("locks", set()), _SHM_BEFORE.get("since", time.time())
    assert isinstance(before, set) and isinstance(since, float)
    left = {str(leftover.lock) for leftover in leftovers() if leftover.lock not in before}
    # The tests' runs' domains and the tests' own.
    left |= {str(port.lock) for port in unlocked_ports(DOMAIN_IDS, since)}
    if left:
        print("\nthe tests left Fast DDS shared-memory files in /dev/shm: "
              f"{', '.join(sorted(left))}", file=sys.stderr)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_report_header() -> str:
    """The numpy dispatch level the engine-equality tests ran at (``make test`` runs them at
    every level the CPU allows, tests.support.dispatch)."""
    from tests.support.dispatch import describe

    return f"numpy dispatch: {describe()}"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The lint tests first: mypy is the longest single test, and started last it would keep
    one of ``make test-fast``'s two workers busy alone at the end."""
    items.sort(key=lambda item: item.path.name != "test_code_quality.py")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None
                            ) -> Generator[None, None, None]:
    """A test without the ``dds`` marker may not start DDS: the test-support helpers refuse
    (tests.support.dds_guard) and so does an rclpy context in this process. Around the whole
    protocol, not a fixture, so that module-scoped fixtures set up for the test are covered."""
    if item.get_closest_marker("dds") is not None:
        yield
        return
    message = f"{item.nodeid} starts DDS but is not marked @pytest.mark.dds"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(NO_DDS, message)
        if importlib.util.find_spec("rclpy") is not None:
            from rclpy.context import Context

            def refuse(*_args: object, **_kwargs: object) -> None:
                raise UnmarkedDdsError(message)

            # rclpy.init goes through Context.init too.
            patch.setattr(Context, "init", refuse)
        yield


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
