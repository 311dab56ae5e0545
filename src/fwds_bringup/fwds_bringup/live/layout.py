"""The Foxglove layout shipped for a formation (``docs/foxglove/fwds_layout.json``): a 3D
panel on ``world`` with ``/formation/markers`` (footprints, targets, obstacles), a plot of each
follower's position error, one of its commands (wheel speed and steering rate), and the
diagnostics. Foxglove's layout format: panels by ``Type!id`` in ``configById``, placed by the
``layout`` tree (``first``, ``second``, ``direction``, ``splitPercentage``).

    ./fwds-env python -m fwds_bringup.live.layout docs/foxglove/fwds_layout.json
        [--followers follower1 follower2]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    MARKERS_TOPIC,
    WORLD_FRAME,
    cmd_drive_topic,
    controller_state_topic,
)

DEFAULT_FOLLOWERS = ("follower1", "follower2")
"""The default scenario's followers, whom the shipped layout plots."""
SCENE, ERRORS, COMMANDS, HEALTH = ("3D!formation", "Plot!position_error", "Plot!commands",
                                   "DiagnosticSummary!health")


def plot_paths(followers: Sequence[str]) -> dict[str, list[tuple[str, str]]]:
    """Each plot's message paths with their labels: ``topic.field[i]``."""
    return {
        ERRORS: [(f"{controller_state_topic(f)}.position[0]", f"{f} position error (m)")
                 for f in followers],
        COMMANDS: [path for f in followers for path in (
            (f"{cmd_drive_topic(f)}.velocity[0]", f"{f} wheel speed (rad/s)"),
            (f"{cmd_drive_topic(f)}.velocity[1]", f"{f} steering rate (rad/s)"))],
    }


def foxglove_layout(followers: Sequence[str] = DEFAULT_FOLLOWERS) -> dict[str, Any]:
    """The layout for a formation of ``followers`` (see the module)."""
    plots = {panel: {"title": title, "paths": [
        {"value": value, "label": label, "enabled": True, "timestampMethod": "headerStamp"}
        for value, label in plot_paths(followers)[panel]],
        "showLegend": True, "legendDisplay": "top", "xAxisVal": "timestamp"}
        for panel, title in ((ERRORS, "Position error"), (COMMANDS, "Commands"))}
    return {
        "configById": {
            SCENE: {"followTf": WORLD_FRAME, "followMode": "follow-none",
                    "topics": {MARKERS_TOPIC: {"visible": True}},
                    "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True,
                                        "frameId": WORLD_FRAME, "size": 40, "divisions": 40}},
                    "cameraState": {"perspective": False, "distance": 30.0, "phi": 0.0,
                                    "thetaOffset": 0.0, "target": [0.0, 0.0, 0.0],
                                    "targetOffset": [0.0, 0.0, 0.0],
                                    "targetOrientation": [0.0, 0.0, 0.0, 1.0],
                                    "fovy": 45.0, "near": 0.5, "far": 5000.0}},
            **plots,
            HEALTH: {"topicToRender": DIAGNOSTICS_TOPIC},
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {"direction": "row", "splitPercentage": 55.0, "first": SCENE,
                   "second": {"direction": "column", "splitPercentage": 40.0, "first": ERRORS,
                              "second": {"direction": "column", "splitPercentage": 55.0,
                                         "first": COMMANDS, "second": HEALTH}}},
    }


def layout_text(followers: Sequence[str] = DEFAULT_FOLLOWERS) -> str:
    return json.dumps(foxglove_layout(followers), indent=2) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description="Write the Foxglove layout of a formation.")
    parser.add_argument("out", type=Path)
    parser.add_argument("--followers", nargs="+", default=list(DEFAULT_FOLLOWERS))
    args = parser.parse_args()
    args.out.write_text(layout_text(args.followers), encoding="utf-8")


if __name__ == "__main__":
    main()
