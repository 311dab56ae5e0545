"""Tracking laws, selectable by name (:class:`ControllerName`), and their typed gains: four
closed-form laws (:data:`CLOSED_FORM_LAWS`) and a model-predictive planner (``mpc``)."""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fwds_kinematics.controllers import backstepping, cascade, front_point, paper
from fwds_kinematics.controllers.backstepping import BacksteppingGains
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.controllers.cascade import CascadeGains
from fwds_kinematics.controllers.front_point import FrontPointGains
from fwds_kinematics.controllers.mpc import MpcGains
from fwds_kinematics.controllers.paper import PaperGains
from fwds_kinematics.reference import Reference, ReferenceKind
from fwds_kinematics.state import Posture

Gains = BacksteppingGains | CascadeGains | FrontPointGains | MpcGains | PaperGains


class ControllerName(enum.Enum):
    """The selectable tracking laws."""

    PAPER = "paper"
    """Eqs. (23)-(24) as printed, on eq. (11) as printed: reproduces the paper's failures."""
    BACKSTEPPING = "backstepping"
    """Eqs. (20)/(22) on the corrected chain, with frame rotation and a denominator floor."""
    CASCADE = "cascade"
    """The speed-scaled law on the corrected chain, with frame rotation."""
    FRONT_POINT = "front_point"
    """The front-point (unicycle) law: no chain, no singularity at phi = ±90 deg."""
    MPC = "mpc"
    """A model-predictive planner over the car's own model, its limits as constraints
    (:mod:`fwds_kinematics.controllers.mpc`)."""


@dataclass(frozen=True)
class LawInfo:
    """How to run a law: its gains type, its command from the follower's posture and
    reference (None for the planner, which :func:`fwds_kinematics.follower.control` runs on
    the leader's motion itself), whether it needs the rotated chain frame, and the reference
    it tracks unless told otherwise."""

    gains_type: type[Any]
    run: Callable[[Any, Posture, Reference, float], LawOutput] | None
    rotates_frame: bool
    default_reference: ReferenceKind


LAWS: dict[ControllerName, LawInfo] = {
    ControllerName.PAPER: LawInfo(PaperGains, paper.control, False, ReferenceKind.EQ11),
    ControllerName.BACKSTEPPING: LawInfo(
        BacksteppingGains, backstepping.control, True, ReferenceKind.FEASIBLE
    ),
    ControllerName.CASCADE: LawInfo(CascadeGains, cascade.control, True, ReferenceKind.FEASIBLE),
    ControllerName.FRONT_POINT: LawInfo(
        FrontPointGains, front_point.control, False, ReferenceKind.FEASIBLE
    ),
    ControllerName.MPC: LawInfo(MpcGains, None, False, ReferenceKind.FEASIBLE),
}

CLOSED_FORM_LAWS = tuple(name for name in ControllerName if LAWS[name].run is not None)
"""The laws whose command is a formula of the error (batched and compiled): the paper's four
(as printed and corrected)."""

MPC_FALLBACK = ControllerName.FRONT_POINT
"""The law (at its default gains) that takes a step whose plan could not be solved."""

__all__ = [
    "CLOSED_FORM_LAWS",
    "LAWS",
    "MPC_FALLBACK",
    "BacksteppingGains",
    "CascadeGains",
    "ControllerName",
    "FrontPointGains",
    "Gains",
    "LawInfo",
    "LawOutput",
    "MpcGains",
    "PaperGains",
]
