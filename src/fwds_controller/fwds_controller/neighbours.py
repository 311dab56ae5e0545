"""A follower controller's safety filter inputs: its settings and obstacles as parameters, and
the other robots' posture broadcasts it keeps clear of (:mod:`fwds_kinematics.safety`).

Parameters (none without the filter): ``safety.margin``, ``safety.gamma``,
``safety.lookahead``, ``safety.hold_time``; ``safety.robots`` (every other robot, the leader
first) with ``safety.wheelbases``, ``safety.wheel_radii`` and ``safety.max_speeds`` (one
each); ``safety.later`` (the followers listed after this one, which yield to it); and the
obstacles (:func:`fwds_sim.ros.params.read_obstacles`).

In lockstep step ``k`` filters from every other robot's broadcast stamped ``t_{k-1}``,
predicted a step on, as the batch engine does (:class:`Heard` says when they are all in); in
realtime from the newest of each, predicted by its age and kept wider from by how far that
robot can have moved since (its top speed times the age).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.obstacles import Obstacle
from fwds_kinematics.prediction import predict
from fwds_kinematics.safety import PAIR_SHARE, Neighbour, SafetySpec
from fwds_kinematics.state import RobotParams
from fwds_sim.ros.params import POSITIVE, Parameters, read_obstacles
from fwds_sim.wire.time import NS_PER_S


@dataclass(frozen=True)
class SafetyConfig:
    """The filter's settings, the other robots (name -> wheelbase, wheel radius, top speed),
    the followers listed after this one, the leader's name and the obstacles."""

    spec: SafetySpec
    robots: dict[str, tuple[float, float, float]]
    later: frozenset[str]
    leader: str
    obstacles: tuple[Obstacle, ...]


def read_safety(p: Parameters, leader: str) -> SafetyConfig | None:
    """The ``safety.*`` and ``obstacles.*`` parameters (None without ``safety.robots``)."""
    robots = p.strings("safety.robots", "the other robots the safety filter keeps clear of "
                       "(the leader first; absent: no filter)", ())
    if not robots:
        return None
    if robots[0] != leader:
        raise p.error("safety.robots", f"the leader ({leader}) first", list(robots))
    cars = [p.numbers(name, f"{what} of each robot of safety.robots", POSITIVE)
            for name, what in (("safety.wheelbases", "the wheelbase (m)"),
                               ("safety.wheel_radii", "the wheel radius (m)"),
                               ("safety.max_speeds", "the top speed (m/s)"))]
    for name, values in zip(("safety.wheelbases", "safety.wheel_radii", "safety.max_speeds"),
                            cars, strict=True):
        if len(values) != len(robots):
            raise p.error(name, f"one per robot of safety.robots ({len(robots)})", list(values))
    spec = SafetySpec(p.number("safety.margin", "clearance kept (m)", None, POSITIVE),
                      p.number("safety.gamma", "barrier rate (1/s)", None, POSITIVE),
                      p.number("safety.lookahead", "front disc's look-ahead (m)", None,
                               POSITIVE),
                      p.number("safety.hold_time", "held this long (s): separation hold",
                               None, POSITIVE))
    later = p.strings("safety.later", "the followers listed after this one", ())
    obstacles = read_obstacles(p)
    return SafetyConfig(spec, {name: (wheelbase, radius, top) for name, wheelbase, radius, top
                               in zip(robots, *cars, strict=True)},
                        frozenset(later), leader, obstacles)


@dataclass
class Heard:
    """The other robots' broadcasts a follower's filter has heard: by stamp (lockstep) and
    the newest of each (realtime)."""

    config: SafetyConfig
    by_stamp: dict[int, dict[str, LeaderMotion]] = field(default_factory=dict)
    newest: dict[str, tuple[int, LeaderMotion]] = field(default_factory=dict)

    def hear(self, robot: str, stamp_ns: int, motion: LeaderMotion) -> None:
        """Take ``robot``'s broadcast stamped ``stamp_ns``."""
        self.by_stamp.setdefault(stamp_ns, {})[robot] = motion
        if robot not in self.newest or stamp_ns > self.newest[robot][0]:
            self.newest[robot] = (stamp_ns, motion)

    def complete(self, stamp_ns: int) -> bool:
        """Every other robot's broadcast stamped ``stamp_ns`` is in."""
        return len(self.by_stamp.get(stamp_ns, {})) == len(self.config.robots)

    def of_step(self, stamp_ns: int, dt: float) -> list[Neighbour]:
        """Lockstep: the broadcasts stamped ``stamp_ns`` (the step before), predicted a step
        on (dropping those of earlier steps)."""
        heard = self.by_stamp.get(stamp_ns, {})
        for old in [stamp for stamp in self.by_stamp if stamp <= stamp_ns]:
            del self.by_stamp[old]
        return [self._neighbour(robot, predict(motion, dt, dt), 0.0)
                for robot, motion in heard.items()]

    def newest_at(self, now_ns: int, dt: float, horizon: float) -> list[Neighbour]:
        """Realtime: the newest of each, predicted by its age (at most ``horizon``) and
        widened by how far it can have moved since."""
        self.by_stamp.clear()
        found = []
        for robot, (stamp_ns, motion) in self.newest.items():
            age = max(0.0, (now_ns - stamp_ns) / NS_PER_S)
            widen = self.config.robots[robot][2] * age
            found.append(self._neighbour(robot, predict(motion, min(age, horizon), dt), widen))
        return found

    def _neighbour(self, robot: str, motion: LeaderMotion, widen: float) -> Neighbour:
        wheelbase, radius, _ = self.config.robots[robot]
        car = RobotParams(motion.model, wheelbase, radius)
        return Neighbour(robot, car, motion, 0.0 if robot == self.config.leader else PAIR_SHARE,
                         widen)
