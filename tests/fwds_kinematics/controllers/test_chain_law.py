"""The pipeline shared by the chain laws (controllers/chain_law.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.chained import to_chain, to_chain_inputs
from fwds_kinematics.controllers.chain_law import (
    MIN_COS,
    ChainTerms,
    apply_chain_law,
    chain_terms,
)
from fwds_kinematics.state import Posture
from tests.support.kinematics_support import WHEELBASE, consistent_reference


def feed_forward(terms: ChainTerms) -> tuple[FloatArray, FloatArray, BoolArray]:
    """The law u = u_d: applied at zero error it must reproduce the reference's inputs."""
    return terms.u1d, terms.u2d, np.zeros(np.shape(terms.u1d), dtype=np.bool_)


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(-10.0, 10.0), y=st.floats(-10.0, 10.0), theta=st.floats(-1.2, 1.2),
    phi=st.floats(-1.2, 1.2), nu=st.floats(-5.0, 5.0), omega=st.floats(-3.0, 3.0),
)
def test_feed_forward_at_zero_error_reproduces_the_reference_inputs(
    x: float, y: float, theta: float, phi: float, nu: float, omega: float
) -> None:
    posture = Posture.of(x, y, theta, phi)
    out = apply_chain_law(feed_forward, posture, consistent_reference(posture, nu, omega),
                          WHEELBASE)
    assert math.isclose(float(out.front_speed), nu, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(float(out.omega), omega, rel_tol=1e-8, abs_tol=1e-8)
    assert not bool(out.guarded)


def test_chain_terms_are_the_chain_error_and_the_reference_chain_inputs() -> None:
    follower = Posture.of(0.1, 0.2, 0.3, 0.1)
    ref = Posture.of(0.0, 0.0, 0.25, 0.15)
    reference = consistent_reference(ref, 1.2, 0.3)
    terms = chain_terms(follower, reference, WHEELBASE)
    z, z_d = to_chain(follower, WHEELBASE), to_chain(ref, WHEELBASE)
    assert float(terms.xi.xi4) == float(z.z1 - z_d.z1)
    assert float(terms.xi.xi3) == float(z.z2 - z_d.z2)
    assert float(terms.z2) == float(z.z2)
    u1d, u2d = to_chain_inputs(np.asarray(1.2 * math.cos(0.15)), np.asarray(0.3),
                               np.asarray(0.25), np.asarray(0.15), WHEELBASE)
    assert float(terms.u1d) == float(u1d)
    assert float(terms.u2d) == float(u2d)


def test_steering_near_ninety_degrees_is_guarded_and_finite() -> None:
    posture = Posture.of(0.0, 0.0, 0.1, math.acos(0.5 * MIN_COS))
    out = apply_chain_law(feed_forward, posture, consistent_reference(posture, 1.0, 0.0),
                          WHEELBASE)
    assert bool(out.guarded)
    assert math.isfinite(float(out.front_speed))
    assert math.isfinite(float(out.omega))


def test_heading_near_ninety_degrees_in_the_chain_frame_is_guarded() -> None:
    # docs/math.md: guard cos(theta') as well as cos(phi). At theta' = 89.9 deg the inverse map
    # divides u1 by cos(theta') = 0.0017; the law must say so rather than pass on a 100-fold
    # speed as an unguarded command.
    follower = Posture.of(0.0, 0.0, math.radians(89.9), 0.0)
    ref = Posture.of(0.0, 0.0, math.radians(80.0), 0.0)
    out = apply_chain_law(feed_forward, follower, consistent_reference(ref, 1.0, 0.0), WHEELBASE)
    assert bool(out.guarded) or abs(float(out.front_speed)) < 10.0
