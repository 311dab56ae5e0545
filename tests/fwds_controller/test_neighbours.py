"""What a follower's safety filter hears of the other robots (neighbours.py): in lockstep the
broadcasts of the step before, exactly; in realtime the newest of each, predicted by its age
and kept wider from by how far that robot can have moved since."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwds_controller.neighbours import Heard, SafetyConfig
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.prediction import predict
from fwds_kinematics.safety import PAIR_SHARE, SafetySpec
from fwds_kinematics.state import ModelKind, Posture
from fwds_sim.wire.time import NS_PER_S

TOP_SPEED = 2.5
CONFIG = SafetyConfig(SafetySpec(margin=0.1), {"leader": (0.5, 0.05, 3.0),
                                               "follower2": (0.5, 0.05, TOP_SPEED)},
                      frozenset(), "leader", ())
DT = 0.02


def _motion(x: float) -> LeaderMotion:
    return LeaderMotion(Posture.of(x, 1.0, 0.3, 0.1), np.asarray(1.0), np.asarray(0.2),
                        0.5, ModelKind.FWDS)


def test_lockstep_hears_the_step_before_predicted_a_step_on_and_unwidened() -> None:
    heard = Heard(CONFIG)
    stamp = 5 * NS_PER_S
    heard.hear("leader", stamp, _motion(0.0))
    assert not heard.complete(stamp)
    heard.hear("follower2", stamp, _motion(2.0))
    assert heard.complete(stamp)
    leader, follower = heard.of_step(stamp, DT)
    assert (leader.their_share, follower.their_share) == (0.0, PAIR_SHARE)
    assert leader.widen == follower.widen == 0.0
    assert follower.motion.posture == predict(_motion(2.0), DT, DT).posture
    assert not heard.complete(stamp)  # taken, and gone


@pytest.mark.parametrize("age", [0.0, 0.05, 0.4])
def test_realtime_widens_an_old_posture_by_the_top_speed_times_its_age(age: float) -> None:
    heard = Heard(CONFIG)
    heard.hear("follower2", NS_PER_S, _motion(1.0))
    heard.hear("follower2", 0, _motion(0.0))  # older than the one held: not taken
    (follower,) = heard.newest_at(NS_PER_S + round(age * NS_PER_S), DT, horizon=0.2)
    assert follower.widen == pytest.approx(TOP_SPEED * age)
    expected = predict(_motion(1.0), min(age, 0.2), DT).posture
    assert math.isclose(float(follower.motion.posture.x), float(expected.x), abs_tol=1e-12)
