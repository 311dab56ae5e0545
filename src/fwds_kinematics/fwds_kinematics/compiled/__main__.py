"""``python -m fwds_kinematics.compiled``: load (compiling where the disk cache lacks them) the
kernels the nodes step on, so that the processes of the first run after a clone or a change
do not all compile them at once (``make setup`` runs it)."""

from __future__ import annotations

from fwds_kinematics.compiled.stepper import prepare
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.state import ModelKind, RobotParams

# One law and one car suffice: every law and model is a run-time code in the same kernels.
law = LAWS[ControllerName.FRONT_POINT]
prepare(RobotParams(ModelKind.FWDS, 0.5),
        ControllerSpec(ControllerName.FRONT_POINT, law.gains_type(), law.default_reference))
