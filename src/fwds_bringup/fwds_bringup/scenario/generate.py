"""Formations of many followers (pure): ``fwds scenario new`` writes a scenario whose
``shape:`` (one of :mod:`fwds_kinematics.shapes`) holds the followers ``spacing`` apart, each
starting near its slot.

Every two slots, and every slot and the leader, are at least ``spacing`` apart; a follower
starts at its slot of the leader's initial posture moved by at most :data:`START_SCATTER`
``* spacing`` along each axis (seeded), so that no two robots' footprints (discs of radius one
wheelbase) overlap at the start.
"""

from __future__ import annotations

import enum
import math

import numpy as np
import yaml

from fwds_kinematics.errors import ConfigError
from fwds_kinematics.shapes import Shape, extent, shape_points

START_SCATTER = 0.1
"""How far (in units of the spacing, per axis) a follower may start from its slot."""
SPACING_IN_WHEELBASES = 3.0
"""The least spacing, in wheelbases: with the scatter, footprints stay apart at the start."""
WHEELBASE = 0.5
"""The generated robots' wheelbase (m): the shipped scenarios' FWDS car."""
LEADER_SPEED = 1.0
"""The leader's speed on every profile (m/s)."""
MAX_FOLLOWERS = 200


class Profile(enum.Enum):
    """The leader's path."""

    CIRCLE = "circle"
    EIGHT = "eight"
    STRAIGHT = "straight"


def _leader_profile(profile: Profile, reach: float) -> tuple[dict[str, object], float]:
    """The leader's profile segment and its initial steering angle (rad). The circle is wide
    enough that the outermost slot moves at most half again the leader's speed."""
    if profile is Profile.CIRCLE:
        radius = round(max(5.0, 2.0 * reach), 1)
        return ({"kind": "circle", "speed": LEADER_SPEED, "radius": radius, "turn": "left"},
                math.atan(WHEELBASE / radius))
    if profile is Profile.EIGHT:
        return {"kind": "figure_eight", "speed": LEADER_SPEED,
                "period": round(max(40.0, 8.0 * reach), 1)}, 0.0
    return {"kind": "straight", "speed": LEADER_SPEED}, 0.0


def new_scenario(followers: int, shape: Shape, spacing: float,
                 profile: Profile = Profile.CIRCLE, seed: int = 0) -> str:
    """A scenario (YAML text) of a leader and ``followers`` followers in ``shape``,
    ``spacing`` (m) apart, the leader on ``profile``; the start scattered by ``seed``.
    :class:`ConfigError` (naming the option) for a count or spacing out of range."""
    if not 1 <= followers <= MAX_FOLLOWERS:
        raise ConfigError("--followers", "--followers", f"1 to {MAX_FOLLOWERS}", followers)
    least = SPACING_IN_WHEELBASES * WHEELBASE
    if not least <= spacing <= 100.0:
        raise ConfigError("--spacing", "--spacing", f"metres in [{least:g}, 100] (at least "
                          f"{SPACING_IN_WHEELBASES:g} wheelbases)", spacing)
    points = shape_points(shape, followers, spacing)
    segment, leader_phi = _leader_profile(profile, extent(points))
    rng = np.random.default_rng(seed)
    robots: dict[str, object] = {
        "leader": {"initial": {"x": 0.0, "y": 0.0, "theta_deg": 0.0,
                               "phi_deg": round(math.degrees(leader_phi), 3)}}}
    for i, (bx, by) in enumerate(points):
        dx, dy = rng.uniform(-START_SCATTER, START_SCATTER, 2) * spacing
        robots[f"follower{i + 1}"] = {
            "follows": "leader",
            "initial": {"x": round(float(bx + dx), 4), "y": round(float(by + dy), 4),
                        "theta_deg": round(float(rng.uniform(-15.0, 15.0)), 3),
                        "phi_deg": 0.0}}
    document = {
        "name": f"{shape.value}_{followers}",
        "description": (f"{followers} FWDS followers in a {shape.value} {spacing:g} m apart "
                        f"behind a leader on a {profile.value} path at {LEADER_SPEED:g} m/s "
                        f"(fwds scenario new, seed {seed})."),
        "defaults": {"model": "fwds", "wheelbase": WHEELBASE, "wheel_radius": 0.05,
                     "limits": {"max_speed": 3.0, "max_steer_rate": 3.0,
                                "max_steer_deg": 89.0}},
        "robots": robots,
        "shape": {"kind": shape.value, "spacing": spacing},
        "leader_profile": [segment],
        "controller": {"name": "front_point"},
        "timing": {"dt": 0.01, "duration": 60.0},
        "realtime": {"car_rate_hz": 100, "controller_rate_hz": 50},
        "convergence_threshold": 0.05,
    }
    return yaml.safe_dump(document, sort_keys=False)
