"""What several verbs share: exit codes, argument types and loading a scenario."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fwds_kinematics.errors import ConfigError

if TYPE_CHECKING:
    from fwds_bringup.dds.orchestrator import Status
    from fwds_bringup.scenario.scenario import Scenario
    from fwds_sim.wire.qos import RealtimeQos

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
"""docs/architecture.md, "Errors and exit codes": 0 success, 1 the run failed or a follower
diverged, 2 bad input."""


CONTROLLERS = ("paper", "backstepping", "cascade", "front_point", "mpc")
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
DEFAULT_REALTIME_INPUTS = "best_effort"
DEFAULT_HISTORY_DEPTH = 10
"""``fwds_sim.wire.qos.DEFAULT_REALTIME``'s reading and depth (tested equal), for the same
reason: the QoS study's choice (docs/decisions.md)."""


@dataclass(frozen=True)
class Applies:
    """When an option applies: its ``condition`` as the user would write it, and the test."""

    condition: str
    holds: Callable[[argparse.Namespace], bool]


def given(args: argparse.Namespace, option: str) -> bool:
    """Whether ``option`` is on the command line (an option whose default is
    ``argparse.SUPPRESS`` is absent from ``args`` unless given)."""
    return hasattr(args, _dest(option))


def value(args: argparse.Namespace, option: str, default: Any) -> Any:
    """``option``'s value, or ``default`` when it is not given."""
    return getattr(args, _dest(option), default)


def _dest(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def refuse_inapplicable(args: argparse.Namespace, rules: Mapping[str, Applies]) -> None:
    """Exit 2 (a :class:`ConfigError`) for the first option given whose rule does not hold:
    every option that does not apply to the chosen mode or hosts is refused the same way."""
    for option, rule in rules.items():
        if given(args, option) and not rule.holds(args):
            raise ConfigError(option, option, f"only with {rule.condition}",
                              value(args, option, None))


def add_repeatable(parser: argparse.ArgumentParser | Any, *names: str, **kwargs: Any) -> None:
    """An option that takes one value or more and may be repeated, the values adding up
    (``--x A B`` as ``--x A --x B``): the one spelling of every repeated option."""
    kwargs.setdefault("default", [])
    parser.add_argument(*names, action="extend", nargs="+", **kwargs)


def controller_choices() -> list[str]:
    """The names ``--controller`` accepts."""
    return list(CONTROLLERS)


def add_no_figures(parser: argparse.ArgumentParser) -> None:
    """The ``--no-figures`` option: metrics and bag only, no PNGs (for scripts)."""
    parser.add_argument("--no-figures", dest="figures", action="store_false",
                        help="draw no PNGs (metrics.json, the bag and report pages "
                             "still written): faster, for scripts")


REALTIME_ONLY = Applies("--mode realtime", lambda args: args.mode == "realtime")
REALTIME_RULES = {"--realtime-inputs": REALTIME_ONLY, "--history-depth": REALTIME_ONLY}
"""The rules of :func:`add_realtime_qos`'s options: realtime only."""


def add_realtime_qos(parser: argparse.ArgumentParser | Any) -> None:
    """``--realtime-inputs`` and ``--history-depth``: a realtime run's data topics (refused in
    lockstep: :data:`REALTIME_ONLY`)."""
    parser.add_argument("--realtime-inputs", choices=REALTIME_INPUTS, default=argparse.SUPPRESS,
                        help="how the nodes and the recorder read the data topics: reliable "
                             "(every sample, repaired) or best_effort (what arrives) "
                             f"(default: {DEFAULT_REALTIME_INPUTS})")
    parser.add_argument("--history-depth", default=argparse.SUPPRESS, metavar="N",
                        help="keep-last depth of the data topics' writers and readers "
                             f"(default: {DEFAULT_HISTORY_DEPTH})")


def realtime_qos(args: argparse.Namespace) -> RealtimeQos:
    """What :func:`add_realtime_qos`'s options say, the defaults where they are not given."""
    from fwds_sim.wire.qos import RealtimeInputs, RealtimeQos

    depth = str(value(args, "--history-depth", DEFAULT_HISTORY_DEPTH))
    if not depth.isdigit() or int(depth) < 1:
        raise ConfigError("--history-depth", "--history-depth",
                          "a whole number of samples >= 1", depth)
    return RealtimeQos(RealtimeInputs(value(args, "--realtime-inputs", DEFAULT_REALTIME_INPUTS)),
                       int(depth))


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
