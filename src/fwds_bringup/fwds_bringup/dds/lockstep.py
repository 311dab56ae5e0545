"""The lockstep clock authority and end detection, without I/O (docs/dds_stack.md,
"Lockstep"): which ``/clock`` ticks are due, and when a run is complete.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fwds_sim.wire.time import NS_PER_S


def step_of(stamp: int, dt: float) -> int:
    """The lockstep step k whose time ``t_k = k dt`` is the stamp ``stamp`` (ns)."""
    return round(stamp / (dt * NS_PER_S))


def step_stamp(k: int, dt: float) -> int:
    """``t_k`` (ns)."""
    return round(k * dt * NS_PER_S)


@dataclass
class Lockstep:
    """Clock authority and end detection of a lockstep run (no I/O).

    Feed it every car's odometry stamps and every robot's command stamps; it says which clock
    ticks are due and when the run is complete, and counts messages per robot so a recording
    that lost one is noticed.
    """

    robots: tuple[str, ...]
    dt: float
    steps: int
    clock_step: int = -1
    """Last step whose clock was published."""
    _odom: dict[int, set[str]] = field(default_factory=dict)
    _answered: set[str] = field(default_factory=set)
    odom_count: dict[str, int] = field(default_factory=dict)
    command_count: dict[str, int] = field(default_factory=dict)

    def odometry(self, robot: str, stamp: int) -> list[int]:
        """Record ``robot``'s odometry at ``stamp`` (ns); the steps whose clock is now due."""
        self.odom_count[robot] = self.odom_count.get(robot, 0) + 1
        self._odom.setdefault(step_of(stamp, self.dt), set()).add(robot)
        due = []
        while len(self._odom.get(self.clock_step + 1, ())) == len(self.robots):
            self.clock_step += 1
            del self._odom[self.clock_step]
            due.append(self.clock_step)
        return due

    def command(self, robot: str, stamp: int) -> None:
        """Record ``robot``'s command answering the state at ``stamp`` (ns)."""
        self.command_count[robot] = self.command_count.get(robot, 0) + 1
        if step_of(stamp, self.dt) == self.steps:
            self._answered.add(robot)

    @property
    def finished(self) -> bool:
        """Every robot's command answering the last step has arrived."""
        return len(self._answered) == len(self.robots)

    def waiting_for(self) -> str:
        """What the next step still waits for, in words."""
        k = self.clock_step + 1
        missing = sorted(set(self.robots) - self._odom.get(k, set()))
        if k <= self.steps and missing:
            return f"odometry of step {k} (t = {k * self.dt:g} s) from {', '.join(missing)}"
        return f"commands answering step {self.steps} from " + ", ".join(
            sorted(set(self.robots) - self._answered))

    def shortfall(self) -> list[str]:
        """Robots whose odometry or commands are not one per step 0..steps."""
        expected = self.steps + 1
        return [f"{robot}: {kind} {counts.get(robot, 0)} of {expected}"
                for kind, counts in (("odometry", self.odom_count),
                                     ("commands", self.command_count))
                for robot in self.robots if counts.get(robot, 0) != expected]
