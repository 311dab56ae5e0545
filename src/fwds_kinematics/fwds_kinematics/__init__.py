"""fwds_kinematics: the FWDS car's kinematics and formation control, as a pure numpy library.

Models (eq. 4 and eq. 2), the corrected chained form, the eq. (11) formation target and its
feasible reference, the tracking laws and a batch simulator; ``compiled/`` holds the same
batch loop as numba kernels (numba imported only when that engine is asked for). No ROS
imports: the nodes in ``fwds_sim`` and ``fwds_controller`` convert messages and call this code.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_kinematics.batch import (
        Formation,
        InitialState,
        LeaderSpec,
        SimResult,
        Timing,
        simulate,
    )
    from fwds_kinematics.compiled.engine import Engine
    from fwds_kinematics.controllers import LAWS, ControllerName
    from fwds_kinematics.errors import ConfigError, FwdsError
    from fwds_kinematics.follower import ControllerSpec, FollowerSpec
    from fwds_kinematics.formation import Slot
    from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Profile, Straight, Turn
    from fwds_kinematics.link import Links, LinkSpec
    from fwds_kinematics.reference import ReferenceKind
    from fwds_kinematics.reshape import SlotTransition, TransitionLimits, least_travel
    from fwds_kinematics.shapes import Shape, shape_points, shape_slots
    from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams

_EXPORTS = {
    "DriveInput": "fwds_kinematics.state",
    "Limits": "fwds_kinematics.state",
    "ModelKind": "fwds_kinematics.state",
    "Posture": "fwds_kinematics.state",
    "RobotParams": "fwds_kinematics.state",
    "Formation": "fwds_kinematics.batch",
    "InitialState": "fwds_kinematics.batch",
    "LeaderSpec": "fwds_kinematics.batch",
    "SimResult": "fwds_kinematics.batch",
    "Timing": "fwds_kinematics.batch",
    "simulate": "fwds_kinematics.batch",
    "Slot": "fwds_kinematics.formation",
    "Shape": "fwds_kinematics.shapes",
    "shape_points": "fwds_kinematics.shapes",
    "shape_slots": "fwds_kinematics.shapes",
    "least_travel": "fwds_kinematics.reshape",
    "SlotTransition": "fwds_kinematics.reshape",
    "TransitionLimits": "fwds_kinematics.reshape",
    "ControllerSpec": "fwds_kinematics.follower",
    "FollowerSpec": "fwds_kinematics.follower",
    "ControllerName": "fwds_kinematics.controllers",
    "LAWS": "fwds_kinematics.controllers",
    "ReferenceKind": "fwds_kinematics.reference",
    "LinkSpec": "fwds_kinematics.link",
    "Links": "fwds_kinematics.link",
    "Circle": "fwds_kinematics.leader",
    "ConstantInputs": "fwds_kinematics.leader",
    "FigureEight": "fwds_kinematics.leader",
    "Profile": "fwds_kinematics.leader",
    "Straight": "fwds_kinematics.leader",
    "Turn": "fwds_kinematics.leader",
    "ConfigError": "fwds_kinematics.errors",
    "FwdsError": "fwds_kinematics.errors",
    "Engine": "fwds_kinematics.compiled.engine",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = [
    "LAWS",
    "Circle",
    "ConfigError",
    "ConstantInputs",
    "ControllerName",
    "ControllerSpec",
    "DriveInput",
    "Engine",
    "FigureEight",
    "FollowerSpec",
    "Formation",
    "FwdsError",
    "InitialState",
    "LeaderSpec",
    "Limits",
    "LinkSpec",
    "Links",
    "ModelKind",
    "Posture",
    "Profile",
    "ReferenceKind",
    "RobotParams",
    "Shape",
    "SimResult",
    "Slot",
    "SlotTransition",
    "Straight",
    "Timing",
    "TransitionLimits",
    "Turn",
    "least_travel",
    "shape_points",
    "shape_slots",
    "simulate",
]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
