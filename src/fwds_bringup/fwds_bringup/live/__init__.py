"""Runs and bags served live to Foxglove over its WebSocket protocol: a running formation as
it is recorded (``fwds run --live``) and a bag with the timeline's play, pause, seek and speed
(``fwds view``). The Foxglove SDK is imported only by the servers, when one starts.
Imports bag, fwds_sim.wire and fwds_kinematics.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.live.playback import Playback, Status
    from fwds_bringup.live.server import BagServer, LiveServer

_EXPORTS = {
    "Playback": "fwds_bringup.live.playback",
    "Status": "fwds_bringup.live.playback",
    "BagServer": "fwds_bringup.live.server",
    "LiveServer": "fwds_bringup.live.server",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["BagServer", "LiveServer", "Playback", "Status"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
