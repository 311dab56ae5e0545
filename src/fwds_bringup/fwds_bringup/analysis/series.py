"""A run's typed time series, as the analysis reads them from its bag: per robot its odometry,
steering and commands (:class:`RobotSeries`), per follower its controller statuses
(:class:`ControllerSeries`), per car its statuses (:class:`CarSeries`), and the whole run
(:class:`RunData`). Times in s from the run's start, lengths in m, angles in rad.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

from fwds_bringup.bag.keys import SCENARIO_KEY
from fwds_bringup.bag.mcap_scan import Truncation
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.errors import ConfigError


@dataclass(frozen=True)
class CarSeries:
    """A car's status (``car_status_name``) at its own, sparser stamps ``time`` (s)."""

    time: FloatArray
    jammed: BoolArray
    jam_events: IntArray
    """Cumulative count of jams so far."""
    saturated: BoolArray
    rejected: IntArray
    """Cumulative count of commands the car refused."""


@dataclass(frozen=True)
class RobotSeries:
    """One robot's motion and commands.

    At the odometry stamps ``time`` (s): front point ``x``, ``y`` (m), heading ``theta`` (rad,
    unwrapped from the quaternion's yaw), steering angle ``phi`` (rad, from joint states),
    front-point speed ``speed`` (m/s, signed: negative when driving backwards) and
    ``yaw_rate`` (rad/s). At the command stamps ``cmd_time`` (s): the drive wheel's commanded
    rate ``cmd_wheel_rate`` (rad/s, the wheel radius is not in the bag) and the steering rate
    ``cmd_omega`` (rad/s). At the odometry stamps again, from joint states: the drive wheel's
    rate ``wheel_rate`` (rad/s) the car holds (NaN where joint states name no drive joint).
    """

    name: str
    time: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    phi: FloatArray
    speed: FloatArray
    yaw_rate: FloatArray
    cmd_time: FloatArray
    cmd_wheel_rate: FloatArray
    cmd_omega: FloatArray
    car: CarSeries
    wheel_rate: FloatArray


@dataclass(frozen=True)
class ControllerSeries:
    """A follower controller's status (``controller_status_name``) at its stamps ``time`` (s).

    Errors in m and rad, the reference posture (m, m, rad, rad), the mode string, and the
    flags and counters of :class:`fwds_sim.wire.contract.ControllerKey`.
    """

    time: FloatArray
    position_error: FloatArray
    heading_error: FloatArray
    reference_x: FloatArray
    reference_y: FloatArray
    reference_theta: FloatArray
    reference_phi: FloatArray
    mode: tuple[str, ...]
    frame_switches: IntArray
    saturated: BoolArray
    guarded: BoolArray
    blown_up: BoolArray
    infeasible: BoolArray
    diverged: BoolArray
    rejected: IntArray
    posture_age: FloatArray
    """The age (s) of the newest leader posture taken at each sample (nan: none yet, or a
    recording older than the key)."""
    solve_time: FloatArray
    """The mpc law's solve (s, wall time) at each sample; nan for the other laws."""
    fallbacks: IntArray
    """The mpc law's samples so far whose plan could not be solved."""


@dataclass(frozen=True)
class LinkSeries:
    """A follower's impaired link, from both sides in the bag: the stamps (s from the run's
    start) of every message sent (the leader's postures, or its controller's commands), and of
    every copy the link delivered, at its log time ``arrival`` (s), with whether the receiver
    could take it (``valid``: not corrupted)."""

    sent: FloatArray
    stamp: FloatArray
    arrival: FloatArray
    valid: BoolArray


@dataclass(frozen=True)
class RunData:
    """Everything the analysis reads from one bag.

    ``scenario_name`` and ``scenario_yaml`` are empty for a bag cut short that lost its
    metadata; ``truncation`` says where such a bag ends (None for a whole bag).
    """

    bag: Path
    scenario_name: str
    scenario_yaml: str
    leader: str
    robots: dict[str, RobotSeries]
    """Every robot, the leader included, by name."""
    followers: dict[str, ControllerSeries]
    """Each follower's controller, by name, in the scenario's order."""
    truncation: Truncation | None = None
    links: dict[str, LinkSeries] = dataclasses.field(default_factory=dict)
    """Followers with a delivered-posture topic (an impaired link), by name."""
    command_links: dict[str, LinkSeries] = dataclasses.field(default_factory=dict)
    """Followers with a delivered-command topic (an impaired command link), by name: the
    ``sent`` stamps are its controller's commands."""
    command_delays_ns: IntArray | None = None
    """A realtime run's bag (log time = receive time; its start stamp is wall time, not 0):
    each command's receive time minus its stamp, the state time it answers (ns). None for
    lockstep and batch bags, whose log times are sim time."""
    recorder_dropouts: int | None = None
    """States (odometry, joint states) the cars said they had published by their last
    status that the bag lacks; None if no car status says."""
    publishers: tuple[dict[str, str | bool], ...] = ()
    """Every publisher the run's recorder saw on the run's topics (bag metadata
    ``fwds.publishers``; none for a batch bag, whose messages no middleware carried)."""

    @functools.cached_property
    def scenario(self) -> Scenario | None:
        """The scenario the bag carries, validated (once); None if it has none (a bag cut
        short, or one from another tool) or its text is not a valid scenario."""
        try:
            return parse_scenario(self.scenario_yaml, f"{self.bag} ({SCENARIO_KEY})")
        except ConfigError:
            return None

    @property
    def end_time(self) -> float:
        """The last odometry stamp of any robot (s): where the run's data ends."""
        return max(float(robot.time[-1]) for robot in self.robots.values())
