"""Taking a subscription's messages with their publisher's GID, through rcl's C API.

rmw hands every taken message's publisher GID to rcl, but rclpy 7.1.6's ``MessageInfo``
leaves it out (newer rclpy has it): :class:`Taker` calls ``rcl_take_serialized_message`` on an
rclpy subscription handle through ctypes, with the ``rmw_message_info_t`` it fills.
"""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

GID_SIZE = 16
"""``RMW_GID_STORAGE_SIZE`` of rmw 7 (Jazzy)."""
_TAKE_FAILED = 401
"""``RCL_RET_SUBSCRIPTION_TAKE_FAILED``: nothing to take."""


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):
    """``rcutils_uint8_array_t``."""

    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):
    _fields_ = [("implementation_identifier", ctypes.c_char_p),
                ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):
    """``rmw_message_info_t`` (rmw 7)."""

    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64), ("publisher_gid", _Gid),
                ("from_intra_process", ctypes.c_bool)]


@cache
def _libraries() -> tuple[ctypes.CDLL, ctypes.CDLL]:
    """rcl and rcutils, as rclpy loaded them (found by their sonames)."""
    rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
    rcutils.rcutils_get_default_allocator.restype = _Allocator
    rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_SerializedMessage),
                                                 ctypes.c_size_t, ctypes.POINTER(_Allocator)]
    rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_SerializedMessage)]
    rcl.rcl_take_serialized_message.argtypes = [
        ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.POINTER(_MessageInfo),
        ctypes.c_void_p]
    return rcl, rcutils


class Taker:
    """Takes one subscription's messages serialized, with their publisher's GID, into one
    buffer that grows as needed."""

    def __init__(self) -> None:
        self._rcl, self._rcutils = _libraries()
        self._buffer = _SerializedMessage()
        allocator = self._rcutils.rcutils_get_default_allocator()
        if self._rcutils.rcutils_uint8_array_init(ctypes.byref(self._buffer), 256,
                                                  ctypes.byref(allocator)):
            msg = "rcutils could not allocate a serialized message buffer"
            raise MemoryError(msg)
        self._info = _MessageInfo()

    def take(self, handle: Any) -> tuple[bytes, bytes] | None:
        """The next message (CDR) and its publisher's GID, or None if there is none."""
        with handle:
            ret = self._rcl.rcl_take_serialized_message(
                handle.pointer, ctypes.byref(self._buffer), ctypes.byref(self._info), None)
        if ret == _TAKE_FAILED:
            return None
        if ret:
            msg = f"rcl_take_serialized_message failed with {ret} on {handle.get_topic_name()}"
            raise RuntimeError(msg)
        return (ctypes.string_at(self._buffer.buffer, self._buffer.buffer_length),
                bytes(self._info.publisher_gid.data))

    def __del__(self) -> None:
        self._rcutils.rcutils_uint8_array_fini(ctypes.byref(self._buffer))
