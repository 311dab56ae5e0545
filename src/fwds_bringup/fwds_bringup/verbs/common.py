"""What several verbs share: exit codes, argument types and loading a scenario."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING

from fwds_kinematics.errors import ConfigError

if TYPE_CHECKING:
    from fwds_bringup.dds.orchestrator import Status
    from fwds_bringup.scenario.scenario import Scenario
    from fwds_sim.wire.qos import RealtimeQos

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
"""docs/architecture.md, "Errors and exit codes": 0 success, 1 the run failed or a follower
diverged, 2 bad input."""


CONTROLLERS = ("paper", "backstepping", "cascade", "front_point")
"""``ControllerName``'s values (a test keeps them equal), spelled out so that parsing arguments
does not import fwds_kinematics and numpy."""
RUN_MODES = ("lockstep", "realtime")
"""``RunMode``'s values (tested equal), for the same reason."""
REFERENCES = ("feasible", "eq11")
"""``ReferenceKind``'s values (tested equal), for the same reason."""
REALTIME_INPUTS = ("reliable", "best_effort")
"""The values of :class:`fwds_sim.wire.qos.RealtimeInputs` (tested equal), for the same
reason."""
ENGINES = ("numba", "numpy")
"""``fwds_kinematics.compiled.engine.Engine``'s values, the default (``DEFAULT_ENGINE``) first
(tested equal), for the same reason."""


def controller_choices() -> list[str]:
    """The names ``--controller`` accepts."""
    return list(CONTROLLERS)


def add_no_figures(parser: argparse.ArgumentParser) -> None:
    """The ``--no-figures`` option: metrics and bag only, no PNGs (for scripts)."""
    parser.add_argument("--no-figures", dest="figures", action="store_false",
                        help="draw no PNGs (metrics.json, the bag and report pages "
                             "still written): faster, for scripts")


def add_realtime_qos(parser: argparse.ArgumentParser) -> None:
    """``--realtime-inputs`` and ``--history-depth``: a realtime run's data topics."""
    parser.add_argument("--realtime-inputs", choices=REALTIME_INPUTS, default=None,
                        help="realtime: how the nodes and the recorder read the data topics: "
                             "reliable (every sample, repaired) or best_effort (what arrives); "
                             "default: README, \"QoS under loss\"")
    parser.add_argument("--history-depth", default=None, metavar="N",
                        help="realtime: keep-last depth of the data topics' writers and "
                             "readers; default: README, \"QoS under loss\"")


def realtime_qos(args: argparse.Namespace) -> RealtimeQos:
    """What :func:`add_realtime_qos`'s options say, the defaults where they are not given."""
    from fwds_sim.wire.qos import DEFAULT_REALTIME, RealtimeInputs, RealtimeQos

    depth = args.history_depth
    if depth is not None and (not depth.isdigit() or int(depth) < 1):
        raise ConfigError("--history-depth", "--history-depth",
                          "a whole number of samples >= 1", depth)
    return RealtimeQos(
        DEFAULT_REALTIME.reading if args.realtime_inputs is None
        else RealtimeInputs(args.realtime_inputs),
        DEFAULT_REALTIME.depth if depth is None else int(depth))


def load(argument: str, controller: str | None) -> Scenario:
    """The scenario file or shipped name ``argument``, every follower on ``controller`` at its
    default gains if one is given."""
    from fwds_bringup.scenario.scenario import default_controller, load_scenario
    from fwds_bringup.scenario.shipped import resolve
    from fwds_kinematics.controllers import ControllerName

    scenario = load_scenario(resolve(argument))
    if controller is None:
        return scenario
    return scenario.with_controller(default_controller(ControllerName(controller)))


def run_exit_code(status: Status, signal: int | None) -> int:
    """The exit code of a run over DDS that ended with ``status``."""
    from fwds_bringup.dds.orchestrator import Status

    if status is Status.INTERRUPTED:
        assert signal is not None
        return 128 + signal  # the shell's convention for "ended by this signal"
    return EXIT_OK if status is Status.OK else EXIT_FAILED


def domain_id(text: str) -> int:
    """An argument type: a ROS_DOMAIN_ID this project may use."""
    from fwds_bringup.dds.env import MAX_DOMAIN_ID

    value = int(text)
    if not 0 <= value <= MAX_DOMAIN_ID:
        msg = f"expected 0..{MAX_DOMAIN_ID}, found {value}"
        raise argparse.ArgumentTypeError(msg)
    return value


def positive(text: str) -> float:
    """An argument type: a finite number > 0."""
    value = float(text)
    if not value > 0 or value == float("inf"):
        msg = f"expected a finite number > 0, found {text}"
        raise argparse.ArgumentTypeError(msg)
    return value


def non_negative(text: str) -> float:
    """An argument type: a finite number >= 0."""
    value = float(text)
    if not 0 <= value < float("inf"):
        msg = f"expected a finite number >= 0, found {text}"
        raise argparse.ArgumentTypeError(msg)
    return value


def pair(separator: str, form: str) -> Callable[[str], tuple[str, str]]:
    """An argument type for ``LEFT<separator>RIGHT``, both sides non-empty; ``form`` shows it."""
    def parse(text: str) -> tuple[str, str]:
        left, sep, right = text.partition(separator)
        if not sep or not left or not right:
            msg = f"expected {form}, found {text!r}"
            raise argparse.ArgumentTypeError(msg)
        return left, right
    return parse
