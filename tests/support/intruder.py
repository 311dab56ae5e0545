"""A hostile node for the security tests: it joins a run's domain and, after each real message
on a guarded topic, publishes a forged one with the same stamp and a QoS every subscription of
the topic matches.

- ``posture``: the leader's posture shifted 3 m to the leader's left (the "shadowing" leader
  of docs/security.md); ``posture:ROBOT``: followed follower ROBOT's broadcast so shifted;
- ``command:ROBOT``: ROBOT's command with the drive wheel reversed at full speed;
- ``clock``: the clock 5 s ahead.

Its publisher appears ``--after`` s after the first real message (printing ``intruding at``
and the wall time), forges for ``--for`` s, then goes (``leaving at`` just before it destroys
the publisher, ``left at`` once the node is gone): the graph shows it only in that window. Run as
``python -m tests.support.intruder KIND --after S --for S`` in the run's DDS environment.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import ok, try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    LEADER_POSTURE_TOPIC,
    broadcast_topic,
    cmd_drive_topic,
)

SHIFT = 3.0
"""How far (m) the forged postures are moved to the leader's left."""
CLOCK_LEAD = 5.0
"""How far (s) the forged clock runs ahead."""
NODE_NAME = "intruder"


def _reliable() -> QoSProfile:
    return QoSProfile(  # type: ignore[no-untyped-call]  # rclpy leaves __init__ untyped
        depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _qos(deadline: bool) -> QoSProfile:
    """Reliable, keep last 100, with a 0.5 s deadline where readers request one (the realtime
    posture): a writer like that matches every reader of the contract."""
    qos = _reliable()
    if deadline:
        qos.deadline = Duration(seconds=0.5)
    return qos


def _shifted(msg: JointState) -> JointState:
    names = list(msg.name)
    x, y, theta = (names.index(f"world_joint/{axis}") for axis in ("x", "y", "theta"))
    positions = list(msg.position)
    heading = positions[theta]
    positions[x] -= SHIFT * math.sin(heading)
    positions[y] += SHIFT * math.cos(heading)
    msg.position = positions
    return msg


def _reversed(msg: JointState) -> JointState:
    velocities = [-20.0 if "wheel" in name else v for name, v in zip(msg.name, msg.velocity,
                                                                      strict=True)]
    msg.velocity = velocities
    return msg


def _ahead(msg: Clock) -> Clock:
    msg.clock.sec += int(CLOCK_LEAD)
    return msg


def _stamp(msg: Any) -> tuple[int, int]:
    stamp = msg.clock if isinstance(msg, Clock) else msg.header.stamp
    return stamp.sec, stamp.nanosec


class Intruder(Node):
    """Forges ``topic``'s messages with ``forge`` in its window."""

    def __init__(self, topic: str, msg_type: Any, forge: Any, after: float, length: float,
                 deadline: bool, copies: int = 1) -> None:
        super().__init__(NODE_NAME)
        self._copies = copies
        self._forge = forge
        self._topic, self._msg_type, self._deadline = topic, msg_type, deadline
        self._pub: Any = None
        self._after, self._length = after, length
        self._first: float | None = None
        self._stamps: set[tuple[int, int]] = set()
        """Stamps seen or forged: the real message of a stamp comes first, then the forged
        one, which this node's own subscription also receives and must not forge again."""
        self.done = False
        self.forged = 0
        self.create_subscription(msg_type, topic, self._on_message, _reliable())

    def _on_message(self, msg: Any) -> None:
        stamp = _stamp(msg)
        if stamp in self._stamps:
            return
        self._stamps.add(stamp)
        now = time.monotonic()
        if self._first is None:
            self._first = now
        elapsed = now - self._first
        if elapsed < self._after or self.done:
            return
        if elapsed > self._after + self._length:
            self.done = True
            return
        if self._pub is None:
            self._pub = self.create_publisher(self._msg_type, self._topic,
                                              _qos(self._deadline))
            print(f"intruding at {time.time():.3f}", flush=True)
        forged = self._forge(msg)
        self._stamps.add(_stamp(forged))
        for _ in range(self._copies):  # more than one: a flood
            self._pub.publish(forged)
        self.forged += self._copies


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("kind", help="posture, posture:ROBOT, clock or command:ROBOT")
    parser.add_argument("--after", type=float, default=0.0)
    parser.add_argument("--for", dest="length", type=float, default=5.0)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--copies", type=int, default=1, help="forgeries per message seen")
    args = parser.parse_args()
    if args.kind == "posture":
        spec = (LEADER_POSTURE_TOPIC, JointState, _shifted, True)
    elif args.kind.startswith("posture:"):
        spec = (broadcast_topic(args.kind.removeprefix("posture:")), JointState, _shifted, True)
    elif args.kind == "clock":
        spec = (CLOCK_TOPIC, Clock, _ahead, False)
    else:
        robot = args.kind.removeprefix("command:")
        spec = (cmd_drive_topic(robot), JointState, _reversed, False)
    rclpy.init()
    node = Intruder(*spec[:3], args.after, args.length, spec[3], args.copies)
    end = time.monotonic() + args.timeout
    try:
        while not node.done and time.monotonic() < end and ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # stopped by the test once the run is over
    except RuntimeError:  # rclpy's RCLError
        # The test's terminate shut the context down between two spins: the next one fails
        # to make its wait's timer (seen in CI) instead of raising ExternalShutdownException.
        if ok():
            raise
    finally:
        # A loaded machine can take a while to destroy a node, and others see the publisher
        # go as soon as it is destroyed, before the node is.
        print(f"leaving at {time.time():.3f}", flush=True)
        node.destroy_node()  # type: ignore[no-untyped-call]
        print(f"left at {time.time():.3f} after forging {node.forged}", flush=True)
        try_shutdown()


if __name__ == "__main__":
    main()
