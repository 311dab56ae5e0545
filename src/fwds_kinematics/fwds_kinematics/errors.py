"""The library's named errors: one base class, one subclass per kind of failure."""

from __future__ import annotations


class FwdsError(Exception):
    """Base of every error this project raises on purpose."""


class ConfigError(FwdsError):
    """A parameter or scenario value is invalid.

    ``source`` names the file (or node), ``field`` the dotted path of the value and ``allowed``
    what would have been accepted, so a user can fix the input without reading code.
    """

    def __init__(self, source: str, field: str, allowed: str, found: object) -> None:
        self.source = source
        self.field = field
        self.allowed = allowed
        self.found = found
        super().__init__(f"{source}: {field}: expected {allowed}, found {found!r}")
