"""Tracking laws, selectable by name (:class:`ControllerName`), and their typed gains."""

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
from fwds_kinematics.controllers.paper import PaperGains
from fwds_kinematics.reference import Reference, ReferenceKind
from fwds_kinematics.state import Posture

Gains = BacksteppingGains | CascadeGains | FrontPointGains | PaperGains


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


@dataclass(frozen=True)
class LawInfo:
    """How to run a law: its gains type, whether it needs the rotated chain frame, and the
    reference it tracks unless told otherwise."""

    gains_type: type[Any]
    run: Callable[[Any, Posture, Reference, float], LawOutput]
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
}

__all__ = [
    "LAWS",
    "BacksteppingGains",
    "CascadeGains",
    "ControllerName",
    "FrontPointGains",
    "Gains",
    "LawInfo",
    "LawOutput",
    "PaperGains",
]
