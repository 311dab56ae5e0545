"""What every tracking law takes and returns.

A law sees the follower's posture and its reference (both in the frame the caller chose) and
returns the front point's speed ``front_speed`` (m/s) and the steering rate ``omega`` (rad/s);
the follower's model turns the speed into its own drive input. ``guarded`` marks where a guard
(a denominator or a cosine floor) changed the law's output.
"""

from __future__ import annotations

from dataclasses import dataclass

from fwds_kinematics.arrays import BoolArray, FloatArray


@dataclass(frozen=True)
class LawOutput:
    """A tracking law's output for one step."""

    front_speed: FloatArray
    omega: FloatArray
    guarded: BoolArray
