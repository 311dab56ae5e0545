"""Compiled tracking laws: the paper's eqs. (23)-(24) as printed, backstepping (eqs. 20/22)
and the speed-scaled cascade on the corrected chain (eqs. 10, 14-16 with its inverse input
map), and the front-point law (docs/math.md).

None is written here: each is the numpy engine's own ``law`` (in its module of
:mod:`fwds_kinematics.controllers`; the chained-form ones over
:func:`~fwds_kinematics.controllers.chain_law.chain_numbers` and
:func:`~fwds_kinematics.controllers.chain_law.from_chain_numbers`), compiled for floats. Every
law takes the follower's posture ``(x, y, theta, phi)`` and its reference posture (m, rad) in
the caller's frame, the reference speed ``nu_d`` (m/s), steering rate ``omega_d`` (rad/s) and
path-direction rate ``psi_rate`` (rad/s), the wheelbase ``d`` (m) and a gains array, and
returns ``(V, omega, guarded)``: the front point's speed (m/s), the steering rate (rad/s) and
whether a guard changed the output.

Gains arrays: paper ``(k1, k2)``; backstepping ``(k1, k2, min_denominator)``; cascade
``(k0, lam, lam**2, lam**3)`` (the powers computed by Python, as the numpy path does);
front point ``(k_x, k_y, k_psi)``.
"""

from __future__ import annotations

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.compiled.jit import kernel
from fwds_kinematics.controllers.backstepping import law as backstepping_law
from fwds_kinematics.controllers.cascade import law as cascade_law
from fwds_kinematics.controllers.chain_law import chain_numbers, from_chain_numbers
from fwds_kinematics.controllers.front_point import law as front_point_law
from fwds_kinematics.controllers.paper import law as paper_law

PAPER, BACKSTEPPING, CASCADE, FRONT_POINT = range(4)


_paper = kernel(paper_law)
_chain = kernel(chain_numbers)
_from_chain = kernel(from_chain_numbers)
_backstepping = kernel(backstepping_law)
_cascade = kernel(cascade_law)


@kernel
def paper(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
          rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray, two: float,
          scalar: bool) -> tuple[float, float, bool]:
    """:func:`fwds_kinematics.controllers.paper.law`; never guarded."""
    nu, omega = _paper(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains[0], gains[1],
                       two, scalar)
    return nu, omega, False


@kernel
def backstepping(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
                 rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray,
                 two: float, scalar: bool) -> tuple[float, float, bool]:
    """:func:`fwds_kinematics.controllers.backstepping.law` on the chain terms."""
    xi1, xi2, xi3, xi4, z2, u1d, u2d = _chain(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d,
                                              d, two, scalar)
    u1, u2, guarded = _backstepping(xi1, xi2, xi3, xi4, z2, u1d, u2d, gains[0], gains[1],
                                    gains[2])
    return _from_chain(u1, u2, th, ph, d, guarded, two, scalar)


@kernel
def cascade(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
            rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray, two: float,
            scalar: bool) -> tuple[float, float, bool]:
    """:func:`fwds_kinematics.controllers.cascade.law` on the chain terms."""
    xi1, xi2, xi3, xi4, _, u1d, u2d = _chain(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d,
                                             two, scalar)
    u1, u2 = _cascade(xi1, xi2, xi3, xi4, u1d, u2d, gains[0], gains[1], gains[2], gains[3])
    return _from_chain(u1, u2, th, ph, d, False, two, scalar)


_front_point = kernel(front_point_law)
"""The numpy engine's own front-point law, compiled for floats."""


@kernel
def front_point(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
                rph: float, nu_d: float, psi_rate_d: float, d: float, gains: FloatArray
                ) -> tuple[float, float, bool]:
    """:func:`fwds_kinematics.controllers.front_point.law` (takes the path-direction rate, not
    ``omega_d``); never guarded."""
    speed, omega = _front_point(x, y, th, ph, rx, ry, rth, rph, nu_d, psi_rate_d, d, gains[0],
                                gains[1], gains[2])
    return speed, omega, False


@kernel
def run_law(law: int, x: float, y: float, th: float, ph: float, rx: float, ry: float,
            rth: float, rph: float, nu_d: float, omega_d: float, psi_rate_d: float, d: float,
            gains: FloatArray, two: float, scalar: bool) -> tuple[float, float, bool]:
    """Dispatch on the law code (PAPER, BACKSTEPPING, CASCADE, FRONT_POINT)."""
    if law == PAPER:
        return paper(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    if law == BACKSTEPPING:
        return backstepping(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    if law == CASCADE:
        return cascade(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    return front_point(x, y, th, ph, rx, ry, rth, rph, nu_d, psi_rate_d, d, gains)
