"""The topic contract as plain strings (docs/dds_stack.md, "Topics"): names, frames, joints, keys.

Everything that writes or reads the topics (the nodes, the batch run's bag writer, the bag
reader behind metrics and reports) takes its names from here, so they cannot drift apart.
No message library is imported: this stays pure.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass

from fwds_kinematics.model_kind import ModelKind


class RunMode(enum.Enum):
    """How a run keeps time (docs/dds_stack.md, "Lockstep" and "Realtime")."""

    LOCKSTEP = "lockstep"
    """Sim time ``t_k = k dt``; a node acts on the inputs stamped with the step it waits for."""
    REALTIME = "realtime"
    """Wall-clock timers; stamps are wall time."""


ROS_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
"""A robot name: one ROS name token (it becomes a topic namespace)."""

# Message types (``pkg/msg/Name``) of the contract's topics.
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
DIAGNOSTIC_ARRAY_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
MARKER_ARRAY_TYPE = "visualization_msgs/msg/MarkerArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
HEADER_TYPE = "std_msgs/msg/Header"
STRING_TYPE = "std_msgs/msg/String"
PARAMETER_EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"

STAMP_OFFSET = {ODOMETRY_TYPE: 4, JOINT_STATE_TYPE: 4, DIAGNOSTIC_ARRAY_TYPE: 4, HEADER_TYPE: 4,
                CLOCK_TYPE: 4}
"""Byte offset in the CDR of each type whose first field is a stamp (right after the 4-byte
encapsulation header); a marker array's first stamp is its first marker's."""

WORLD_FRAME = "world"
LEADER_POSTURE_TOPIC = "/formation/leader_posture"
DIAGNOSTICS_TOPIC = "/diagnostics"
MARKERS_TOPIC = "/formation/markers"
CLOCK_TOPIC = "/clock"
PARAMETER_EVENTS_TOPIC = "/parameter_events"
"""rcl_interfaces/ParameterEvent: every rclpy node's, on each parameter it declares or sets
(a slot set while running, docs/dds_stack.md); recorded, outside the run's publisher census."""
READY_TOPIC = "/fwds/ready"
"""std_msgs/String: a node's name, once its publishers have matched (docs/dds_stack.md)."""
START_TOPIC = "/fwds/start"
"""std_msgs/Header: the orchestrator's start signal (stamp 0 in lockstep, start wall time in
realtime)."""

STEER_JOINT = "front_steer"
"""Steering joint: position phi (rad), velocity omega (rad/s)."""
POSTURE_JOINTS = ("world_joint/x", "world_joint/y", "world_joint/theta")
"""Planar virtual joint of the leader's broadcast posture (m, m, rad)."""

DRIVE_JOINTS = {ModelKind.FWDS: "front_wheel", ModelKind.CONVENTIONAL: "rear_wheel"}
"""The driven wheel's joint: velocity nu / wheel_radius (rad/s)."""


def odom_topic(robot: str) -> str:
    """nav_msgs/Odometry of the front point (docs/dds_stack.md, "Topics")."""
    return f"/{robot}/odom"


def joint_states_topic(robot: str) -> str:
    """sensor_msgs/JointState: steering angle and rate, driven wheel's rate."""
    return f"/{robot}/joint_states"


def cmd_drive_topic(robot: str) -> str:
    """sensor_msgs/JointState command: drive wheel (rad/s) and steering rate (rad/s)."""
    return f"/{robot}/cmd_drive"


def broadcast_topic(robot: str) -> str:
    """sensor_msgs/JointState: a followed follower's posture, broadcast to the robots that
    follow it (the message and QoS of :data:`LEADER_POSTURE_TOPIC`, from its controller)."""
    return f"/formation/{robot}/posture"


def followed_topic(followed: str, leader: str) -> str:
    """Where the robot ``followed`` broadcasts its posture: the leader on
    :data:`LEADER_POSTURE_TOPIC`, a follower on :func:`broadcast_topic`."""
    return LEADER_POSTURE_TOPIC if followed == leader else broadcast_topic(followed)


def is_posture_broadcast(topic: str) -> bool:
    """Whether ``topic`` is the leader's posture or a followed follower's."""
    return topic == LEADER_POSTURE_TOPIC or (topic.startswith("/formation/")
                                             and topic.endswith("/posture"))


def delivered_posture_topic(robot: str) -> str:
    """The leader postures a follower's impaired link delivered to it (each copy as it
    arrived, corrupted ones damaged), beside what the leader sent on
    :data:`LEADER_POSTURE_TOPIC`."""
    return f"/{robot}/leader_posture"


def delivered_command_topic(robot: str) -> str:
    """The drive commands a follower's impaired command link delivered to its car (each copy
    as it arrived, corrupted ones damaged), beside what its controller sent on
    :func:`cmd_drive_topic`."""
    return f"/{robot}/cmd_drive_delivered"


def command_link_status_topic(robot: str) -> str:
    """diagnostic_msgs/DiagnosticArray: the status of follower ``robot``'s command link node,
    as :func:`link_status_topic` for its posture link."""
    return f"/{robot}/command_link_status"


def command_link_status_name(robot: str) -> str:
    """diagnostic_msgs/DiagnosticStatus.name of follower ``robot``'s command link."""
    return f"fwds/{robot}/command_link"


def link_status_topic(robot: str) -> str:
    """diagnostic_msgs/DiagnosticArray: the status of follower ``robot``'s posture link node,
    one per leader posture it handled, stamped as that posture (in lockstep, the step whose
    copies it has just delivered)."""
    return f"/{robot}/link_status"


class Carried(enum.Enum):
    """What a follower's link carries."""

    POSTURE = "posture"
    """The leader's posture, from the leader to the follower's controller."""
    COMMAND = "command"
    """The controller's commands, to the follower's car."""


@dataclass(frozen=True)
class LinkTopics:
    """One link of a follower, as the contract names it: the side sent on, the side its link
    node delivers on, the link node's status topic and its status's name."""

    sent: str
    delivered: str
    status: str
    status_name: str

    def inputs(self, impaired: bool, mode: RunMode) -> tuple[str, ...]:
        """What the receiver subscribes: on a perfect link the sent side itself; over a link
        node its copies and, in lockstep, the link's status, which says when a step's copies
        are all in."""
        if not impaired:
            return (self.sent,)
        return (self.delivered, *((self.status,) if mode is RunMode.LOCKSTEP else ()))


def link_topics(robot: str, carries: Carried, source: str = LEADER_POSTURE_TOPIC) -> LinkTopics:
    """Follower ``robot``'s link that ``carries`` postures (from the ``source`` broadcast: the
    robot it follows) or commands."""
    if carries is Carried.POSTURE:
        return LinkTopics(source, delivered_posture_topic(robot),
                          link_status_topic(robot), link_status_name(robot))
    return LinkTopics(cmd_drive_topic(robot), delivered_command_topic(robot),
                      command_link_status_topic(robot), command_link_status_name(robot))


def base_frame(robot: str) -> str:
    """The child frame of a robot's odometry."""
    return f"{robot}/base_link"


def controller_status_name(robot: str) -> str:
    """diagnostic_msgs/DiagnosticStatus.name of a follower's controller."""
    return f"fwds/{robot}/controller"


def controller_state_topic(robot: str) -> str:
    """sensor_msgs/JointState: follower ``robot``'s controller numbers at the control rate
    (:mod:`fwds_sim.wire.controller_state`)."""
    return f"/{robot}/controller_state"


def car_status_name(robot: str) -> str:
    """diagnostic_msgs/DiagnosticStatus.name of a simulated car."""
    return f"fwds/{robot}/car"


def link_status_name(robot: str) -> str:
    """diagnostic_msgs/DiagnosticStatus.name of follower ``robot``'s posture link."""
    return f"fwds/{robot}/link"


def driver_status_name(robot: str) -> str:
    """diagnostic_msgs/DiagnosticStatus.name of the leader's driver (``robot`` is the leader)."""
    return f"fwds/{robot}/driver"


class ControllerKey:
    """KeyValue keys of a controller's status; values are ``repr`` of floats or ints."""

    POSITION_ERROR = "position_error_m"
    HEADING_ERROR = "heading_error_rad"
    REFERENCE_X = "reference_x_m"
    REFERENCE_Y = "reference_y_m"
    REFERENCE_THETA = "reference_theta_rad"
    REFERENCE_PHI = "reference_phi_rad"
    STATE_X = "state_x_m"
    """The follower's own posture the sample answers (the driver draws its markers from it)."""
    STATE_Y = "state_y_m"
    STATE_THETA = "state_theta_rad"
    STATE_PHI = "state_phi_rad"
    MODE = "mode"
    FRAME_SWITCHES = "frame_switches"
    SATURATED = "saturated"
    GUARDED = "guarded"
    BLOWN_UP = "blown_up"
    INFEASIBLE = "infeasible"
    DIVERGED = "diverged"
    POSTURE_AGE = "posture_age_s"
    """How old the newest leader posture taken was when the sample was answered (realtime:
    by the wall clock; lockstep: whole steps); nan before the first."""
    REJECTED = "rejected_messages"
    SOLVE_TIME = "solve_time_s"
    """The mpc law's solve at the sample (wall time); nan for the closed-form laws."""
    FALLBACKS = "fallbacks"
    """The mpc law's samples so far whose plan could not be solved (its fallback law took
    them)."""
    SLOT_DISTANCE = "slot_distance_m"
    """The slot at the sample (moving during a transition); in the status only, as the next
    three."""
    SLOT_BEARING = "slot_bearing_rad"
    LAW = "law"
    """The law that answered the sample (a controller event or a set may switch it)."""
    FOLLOWS = "follows"
    """The robot whose broadcast the sample answered."""
    YIELDS_TO = "yields_to"
    """In separation hold or deadlock: whom its tightest safety barrier is with (a robot,
    ``obstacle``); "" otherwise."""


class CarKey:
    """KeyValue keys of a car's status."""

    JAMMED = "jammed"
    JAM_EVENTS = "jam_events"
    SATURATED = "saturated"
    REJECTED = "rejected_commands"
    STATES_PUBLISHED = "states_published"
    """The states (an odometry and a joint state each) published so far: what the recorder
    should hold of them up to the status's stamp."""


class LinkKey:
    """KeyValue keys of a link node's status; values are decimal integers."""

    DELIVERED_NOW = "delivered_now"
    """Copies it republished on handling this posture (lockstep: those due at this step)."""
    SENT = "sent"
    DELIVERED = "delivered"
    """Messages of which at least one copy arrived."""
    LOST = "lost"
    OUTAGE = "outage"
    DUPLICATED = "duplicated"
    HELD_BACK = "held_back"
    CORRUPTED = "corrupted"
    IN_FLIGHT = "in_flight"
    REJECTED = "rejected_messages"


class DriverKey:
    """KeyValue keys of the leader driver's status."""

    SATURATED = "saturated"
    JAMMED = "jammed"
    REJECTED = "rejected_messages"


class Mode:
    """Values of ``ControllerKey.MODE`` (on the controller state topic, the index in
    :data:`MODES`)."""

    TRACKING = "tracking"
    STALE_INPUT = "stale input"
    STOPPED = "stopped"
    LEADER_CONFLICT = "leader conflict"
    """The leader posture has a publisher besides the leader's driver: slowing to a stop
    (``leader_conflict: hold``)."""
    SEPARATION_HOLD = "separation hold"
    """The safety filter has been changing the command for longer than its hold time."""
    DEADLOCK = "deadlock"
    """In separation hold and nearly stopped (:mod:`fwds_kinematics.safety`)."""


MODES = (Mode.TRACKING, Mode.STALE_INPUT, Mode.LEADER_CONFLICT, Mode.STOPPED,
         Mode.SEPARATION_HOLD, Mode.DEADLOCK)
"""The modes in the order of their codes on the controller state topic."""
