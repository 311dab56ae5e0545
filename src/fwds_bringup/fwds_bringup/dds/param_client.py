"""A client of a running node's standard parameter services (rcl_interfaces), as
``ros2 param`` is: list, get, set and dump, over DDS confined to loopback.

A value to set is read as ``ros2 param set`` reads it (YAML: ``3`` an integer, ``3.0`` a
double, ``true`` a bool, ``[1.0, 2.0]`` an array, anything else a string). A node that does not
answer within the timeout is a :class:`~fwds_bringup.dds.errors.RunError`; a value it refuses is
a :class:`~fwds_bringup.dds.errors.ParameterRefusedError` with the node's reason.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import get_parameter_value, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from fwds_bringup.dds.env import check_confined
from fwds_bringup.dds.errors import ParameterRefusedError, RunError

DEFAULT_TIMEOUT = 5.0
"""How long (s) to wait for the node's services and for each answer."""


@dataclass
class ParameterSession:
    """One node's parameter services, from a short-lived node of this process."""

    client: AsyncParameterClient
    executor: SingleThreadedExecutor
    node_name: str
    timeout: float

    def _answer(self, future: Future) -> Any:
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done():  # type: ignore[no-untyped-call]
            raise RunError(f"{self.node_name} did not answer within {self.timeout:g} s")
        return future.result()  # type: ignore[no-untyped-call]

    def names(self) -> list[str]:
        """Every parameter the node has, sorted."""
        return sorted(self._answer(self.client.list_parameters()).result.names)

    def values(self, names: list[str]) -> dict[str, Any]:
        """The values of ``names`` (None for one the node does not have)."""
        answer = self._answer(self.client.get_parameters(names))
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, answer.values, strict=True)}

    def set(self, name: str, text: str) -> None:
        """Set ``name`` to the value ``text`` reads as; :class:`ParameterRefusedError` if the node
        refuses it."""
        message = ParameterMsg(name=name, value=get_parameter_value(text))
        (result,) = self._answer(self.client.set_parameters([message])).results
        if not result.successful:
            raise ParameterRefusedError(self.node_name, name, text, result.reason)


@contextmanager
def parameter_session(node_name: str, domain_id: int,
                      timeout: float = DEFAULT_TIMEOUT) -> Iterator[ParameterSession]:
    """A session with ``node_name``'s parameter services in ``domain_id``; a
    :class:`RunError` if they do not show within ``timeout`` (s)."""
    check_confined({**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
    context = Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(f"fwds_param_{os.getpid()}", context=context,
                                 start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        full_name = node_name if node_name.startswith("/") else f"/{node_name}"
        client = AsyncParameterClient(node, full_name)
        deadline = time.monotonic() + timeout
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise RunError(f"no node {full_name} in domain {domain_id} (its parameter "
                               f"services did not show within {timeout:g} s)")
            executor.spin_once(timeout_sec=0.05)
        yield ParameterSession(client, executor, full_name, timeout)
    finally:
        context.try_shutdown()
