"""One interface over the two car models: :data:`MODELS` maps a :class:`ModelKind` to it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fwds_kinematics import conventional_model, fwds_model
from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.state import ModelKind

Derivative = Callable[
    [FloatArray, FloatArray, FloatArray, FloatArray, float],
    tuple[FloatArray, FloatArray, FloatArray, FloatArray],
]
SpeedMap = Callable[[FloatArray, FloatArray], FloatArray]


def _never_jams(phi: FloatArray, nu: FloatArray, jam_angle: float) -> BoolArray:
    del nu, jam_angle
    return np.zeros(np.shape(phi), dtype=np.bool_)


@dataclass(frozen=True)
class CarModel:
    """A kinematic model: posture derivative, jam condition and its drive-speed convention.

    ``derivative(theta, phi, nu, omega, d)`` returns (x', y', theta', phi') of the front-point
    posture; ``front_speed(nu, phi)`` is the front point's speed produced by drive ``nu``;
    ``drive_speed`` is its inverse; ``front_speed_rate(V, phi, omega)`` is that speed's rate of
    change at held drive; ``yaw_rate_slope(nu, phi, d)`` is d(theta')/d(phi) at held
    drive; ``jammed(phi, nu, jam_angle)`` says where the car jams.
    """

    kind: ModelKind
    derivative: Derivative
    front_speed: SpeedMap
    drive_speed: SpeedMap
    front_speed_rate: Callable[[FloatArray, FloatArray, FloatArray], FloatArray]
    yaw_rate_slope: Callable[[FloatArray, FloatArray, float], FloatArray]
    jammed: Callable[[FloatArray, FloatArray, float], BoolArray]


MODELS: dict[ModelKind, CarModel] = {
    ModelKind.FWDS: CarModel(
        ModelKind.FWDS,
        fwds_model.derivative,
        fwds_model.front_speed,
        fwds_model.drive_speed,
        fwds_model.front_speed_rate,
        fwds_model.yaw_rate_slope,
        _never_jams,
    ),
    ModelKind.CONVENTIONAL: CarModel(
        ModelKind.CONVENTIONAL,
        conventional_model.derivative,
        conventional_model.front_speed,
        conventional_model.drive_speed,
        conventional_model.front_speed_rate,
        conventional_model.yaw_rate_slope,
        conventional_model.jammed,
    ),
}
