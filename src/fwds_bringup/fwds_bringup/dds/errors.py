"""The DDS layer's errors: :class:`RunError` and one subclass per way a run over DDS fails
(the ``fwds`` command maps them all to exit code 1).

Only the standard library and :mod:`fwds_kinematics.errors` here, so the command can name
these classes without loading rclpy.
"""

from __future__ import annotations

from pathlib import Path

from fwds_kinematics.errors import ConfigError, FwdsError


class RunError(FwdsError):
    """A run over DDS (``fwds run``, ``fwds recontrol``) started but could not finish."""


class RunFailedError(RunError):
    """The run could not go on: the gate did not open, it stalled, or data went missing."""


class ChildExitedError(RunError):
    """A child exited while the run needed it: its name, exit code and last log lines."""

    def __init__(self, name: str, returncode: int, log: Path, tail: str,
                 nodes: tuple[str, ...] = ()) -> None:
        self.name = name
        self.returncode = returncode
        self.log = log
        self.tail = tail
        self.nodes = nodes or (name,)
        how = (f"was killed by signal {-returncode}" if returncode < 0
               else f"exited with code {returncode}")
        what = (f"node {name}" if not nodes else
                f"process {name} (nodes {', '.join(nodes)})")
        super().__init__(f"{what} {how} (log: {log}); its last lines:\n{tail}")


class RecontrolFailedError(RunError):
    """The controller did not answer a step in time, or the gate did not open."""


class ParameterRefusedError(ConfigError):
    """A running node refused a parameter's value (``fwds param set``: exit code 2, as bad
    input): ``reason`` is the node's own."""

    def __init__(self, node: str, name: str, value: str, reason: str) -> None:
        super().__init__(node, name, f"a value the node accepts (it says: "
                         f"{reason or 'no reason given'})", value)
        self.reason = reason
