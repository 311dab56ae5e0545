"""The orchestrator's session helpers, shared by ``fwds run``, ``fwds replay`` and ``fwds
recontrol``: stop requests from signals, the run directory and its DDS environment, and
message classes by type name.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.dds.env import check_confined, child_environment, free_domain
from fwds_kinematics.errors import ConfigError
from fwds_sim.ros.messages import message_class as rclpy_message_class


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``; a :class:`ConfigError` if not installed."""
    try:
        return rclpy_message_class(msgtype)
    except (ImportError, AttributeError, ValueError):
        raise ConfigError(msgtype, "type", "a message type installed here",
                          "not found") from None


@dataclass
class StopRequest:
    """Set by the orchestrator's signal handlers; polled between executor slices."""

    signal: int | None = None


# The variables that decide where this process's own DDS participant talks.
_DDS_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                  "FASTRTPS_DEFAULT_PROFILES_FILE")


@contextmanager
def stop_on_signals(stop: StopRequest) -> Iterator[None]:
    """Turn SIGINT and SIGTERM into a stop request (restoring the old handlers after)."""
    def request(signum: int, _: FrameType | None) -> None:
        stop.signal = signum

    previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def confined(env: Mapping[str, str],
             check: Callable[[Mapping[str, str]], None] = check_confined) -> Iterator[None]:
    """This process's own DDS settings from ``env``, as ``check`` allows (restored after)."""
    previous = {name: os.environ.get(name) for name in _DDS_VARIABLES}
    os.environ.update({name: env[name] for name in _DDS_VARIABLES})
    try:
        check(os.environ)
        yield
    finally:
        for name, value in previous.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def prepare_run_directory(run_dir: RunDirectory, overwrite: bool, domain_id: int | None,
                          participants: int, result: Path) -> tuple[int, dict[str, str]]:
    """Make ``run_dir`` ready for a run of ``participants`` DDS participants, its ``result``
    file not there yet: the domain (a free one unless given) and the children's environment,
    checked confined to loopback first."""
    domain = domain_id if domain_id is not None else free_domain(participants=participants)
    env = child_environment(os.environ, domain)
    check_confined(env)
    run_dir.prepare(overwrite)
    # Past prepare(), anything an earlier run left here may go: it must not pass for this one's.
    run_dir.clear_outputs(result)
    return domain, env
