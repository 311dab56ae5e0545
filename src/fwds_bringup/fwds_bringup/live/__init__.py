"""Runs and bags served live to Foxglove over its WebSocket protocol: a bag with the timeline's
play, pause, seek and speed (``fwds view``). The Foxglove SDK is imported only here, and only
when a server starts."""

from fwds_bringup.live.playback import Playback, Status

__all__ = ["Playback", "Status"]
