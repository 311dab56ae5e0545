"""The run's nodes' parameters for Foxglove's Parameters panel (``fwds run --live``): each
named ``<node>.<parameter>`` (``/controller_follower1.slot.distance``), read and set through
the node's standard parameter services, as ``fwds param`` does.

A node of its own (its own rclpy context in the run's domain) answers the server's calls, one
at a time, from whichever thread the server calls on. A value Foxglove sends as a number is
set as the type the parameter has (an integral 3.0 to an integer parameter as 3); a value the
node refuses comes back as the node's reason
(:class:`~fwds_bringup.live.server.Refusal`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from fwds_bringup.dds.param_client import DEFAULT_TIMEOUT
from fwds_bringup.live.server import Refusal

SEPARATOR = "."
"""Between a node's name and its parameter's in the names Foxglove shows."""


class NodeParameters:
    """The parameters of ``nodes`` (full names, ``/controller_follower1``) in ``domain_id``
    (see the module). Close it when the run ends."""

    def __init__(self, nodes: Sequence[str], domain_id: int,
                 timeout: float = DEFAULT_TIMEOUT) -> None:
        self._lock = threading.Lock()
        self._timeout = timeout
        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node("fwds_live_parameters", context=self._context,
                                     start_parameter_services=False)
            self._executor = SingleThreadedExecutor(context=self._context)
            self._executor.add_node(node)
            self._clients = {name: AsyncParameterClient(node, name) for name in nodes}
        except BaseException:
            self._context.try_shutdown()
            raise

    def close(self) -> None:
        self._context.try_shutdown()

    def get(self, names: Sequence[str]) -> dict[str, Any]:
        """The values of ``names`` (every parameter of every node that answers when empty);
        a name no node has is left out."""
        with self._lock:
            wanted = self._by_node(names) if names else {
                node: self._names(node) for node in self._ready()}
            return {f"{node}{SEPARATOR}{name}": value
                    for node, params in wanted.items()
                    for name, value in self._values(node, params).items() if value is not None}

    def set(self, values: dict[str, Any]) -> list[Refusal]:
        """Set each ``<node>.<parameter>`` to its value; what the nodes refused."""
        refused = []
        with self._lock:
            for node, params in self._by_node(list(values)).items():
                current = self._types(node, params)
                for name in params:
                    full = f"{node}{SEPARATOR}{name}"
                    reason = self._set(node, name, _as(values[full], current.get(name)))
                    if reason is not None:
                        refused.append(Refusal(full, reason))
        return refused

    def _by_node(self, names: Sequence[str]) -> dict[str, list[str]]:
        found: dict[str, list[str]] = {}
        for full in names:
            node, _, name = full.partition(SEPARATOR)
            if node in self._clients and name:
                found.setdefault(node, []).append(name)
        return found

    def _ready(self) -> list[str]:
        """The nodes whose parameter services are discovered, waiting up to the timeout for
        all of them: a node that has just started may not be in this node's graph yet."""
        deadline = time.monotonic() + self._timeout
        while True:
            ready = [node for node, client in self._clients.items()
                     if client.services_are_ready()]
            if len(ready) == len(self._clients) or time.monotonic() >= deadline:
                return ready
            self._executor.spin_once(timeout_sec=0.05)

    def _names(self, node: str) -> list[str]:
        answer = self._answer(node, self._clients[node].list_parameters())
        return [] if answer is None else sorted(answer.result.names)

    def _fetched(self, node: str, names: list[str]) -> dict[str, Any]:
        """``node``'s ``names`` as its service answers (``ParameterValue`` messages); none
        without an answer."""
        answer = self._answer(node, self._clients[node].get_parameters(names))
        return {} if answer is None else dict(zip(names, answer.values, strict=True))

    def _values(self, node: str, names: list[str]) -> dict[str, Any]:
        return {name: parameter_value_to_python(value)
                for name, value in self._fetched(node, names).items()
                if value.type != ParameterType.PARAMETER_NOT_SET}

    def _types(self, node: str, names: list[str]) -> dict[str, int]:
        return {name: value.type for name, value in self._fetched(node, names).items()}

    def _set(self, node: str, name: str, value: Any) -> str | None:
        try:
            parameter = Parameter(name, value=value)  # type: ignore[no-untyped-call]
            message: ParameterMsg = parameter.to_parameter_msg()  # type: ignore[no-untyped-call]
        except TypeError as error:
            return f"not a ROS parameter value: {error}"
        answer = self._answer(node, self._clients[node].set_parameters([message]))
        if answer is None:
            return f"{node} did not answer within {self._timeout:g} s"
        (result,) = answer.results
        return None if result.successful else str(result.reason)

    def _answer(self, node: str, future: Future) -> Any:
        deadline = time.monotonic() + self._timeout
        while not future.done() and time.monotonic() < deadline:  # type: ignore[no-untyped-call]
            self._executor.spin_once(timeout_sec=0.05)
        return future.result() if future.done() else None  # type: ignore[no-untyped-call]


def _as(value: Any, kind: int | None) -> Any:
    """``value`` as a parameter of ``kind`` takes it: Foxglove sends every number as a double."""
    if kind == ParameterType.PARAMETER_INTEGER and isinstance(value, float) and value.is_integer():
        return int(value)
    if kind == ParameterType.PARAMETER_INTEGER_ARRAY and isinstance(value, list) and all(
            isinstance(v, float) and v.is_integer() for v in value):
        return [int(v) for v in value]
    return value
