"""Typed reading of a parsed YAML document, with errors that name file, field and what is allowed.

:class:`Section` wraps one mapping of the document. Each accessor validates one key and
remembers it; :meth:`Section.close` then rejects any key nobody asked for, so a typo in a
scenario is an error, not a silently ignored value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from fwds_kinematics.errors import ConfigError


class Section:
    """One mapping of a document at dotted path ``path`` inside file ``source``."""

    def __init__(self, source: str, path: str, value: object) -> None:
        if not isinstance(value, Mapping):
            raise ConfigError(source, path or "(document)", "a mapping of keys to values",
                              value)
        self.source = source
        self.path = path
        self._values: Mapping[Any, Any] = value
        self._seen: set[str] = set()

    def _field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, allowed: str, found: object) -> ConfigError:
        """An error about ``key`` of this section."""
        return ConfigError(self.source, self._field(key), allowed, found)

    def has(self, key: str) -> bool:
        """Whether ``key`` is present (and counts it as known)."""
        self._seen.add(key)
        return key in self._values

    def keys(self) -> list[str]:
        """All keys, each checked to be a string."""
        keys = []
        for key in self._values:
            if not isinstance(key, str):
                raise ConfigError(self.source, self.path or "(document)", "string keys", key)
            keys.append(key)
        return keys

    def _raw(self, key: str, default: object) -> object:
        self._seen.add(key)
        if key in self._values:
            return self._values[key]
        if default is _REQUIRED:
            raise self.error(key, "a value (this field is required)", None)
        return default

    def number(self, key: str, default: object = None, *, positive: bool = False,
               minimum: float | None = None, maximum: float | None = None) -> float:
        """A finite number, optionally ``> 0`` or within ``[minimum, maximum]``."""
        value = self._raw(key, _REQUIRED if default is None else default)
        allowed = "a finite number"
        if positive:
            allowed += " > 0"
        if minimum is not None:
            allowed += f" >= {minimum:g}"
        if maximum is not None:
            allowed += f" <= {maximum:g}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, allowed, value)
        number = float(value)
        if (not math.isfinite(number) or (positive and number <= 0.0)
                or (minimum is not None and number < minimum)
                or (maximum is not None and number > maximum)):
            raise self.error(key, allowed, value)
        return number

    def integer(self, key: str, default: int, *, minimum: int) -> int:
        """An integer ``>= minimum``."""
        value = self._raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(key, f"an integer >= {minimum}", value)
        return value

    def flag(self, key: str, default: bool) -> bool:
        """true or false."""
        value = self._raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        return value

    def string(self, key: str, default: str | None = None, *,
               choices: tuple[str, ...] | None = None) -> str:
        """A string, optionally one of ``choices``."""
        value = self._raw(key, _REQUIRED if default is None else default)
        allowed = f"one of {', '.join(choices)}" if choices else "a string"
        if not isinstance(value, str) or (choices is not None and value not in choices):
            raise self.error(key, allowed, value)
        return value

    def section(self, key: str, default: Mapping[str, object] | None = None) -> Section:
        """A nested mapping."""
        return Section(self.source, self._field(key),
                       self._raw(key, _REQUIRED if default is None else default))

    def sections(self, key: str) -> list[Section]:
        """A non-empty list of mappings (a single mapping is taken as a list of one)."""
        value = self._raw(key, _REQUIRED)
        items = [value] if isinstance(value, Mapping) else value
        if not isinstance(items, list) or not items:
            raise self.error(key, "a mapping or a non-empty list of mappings", value)
        return [Section(self.source, f"{self._field(key)}[{i}]", item)
                for i, item in enumerate(items)]

    def sequence(self, key: str, default: list[object]) -> list[object]:
        """A list (its items checked by the caller)."""
        value = self._raw(key, default)
        if not isinstance(value, list):
            raise self.error(key, "a list", value)
        return value

    def close(self) -> None:
        """Reject every key that no accessor asked for."""
        unknown = [key for key in self.keys() if key not in self._seen]
        if unknown:
            known = ", ".join(sorted(self._seen)) or "no keys"
            raise self.error(unknown[0], f"one of the known keys ({known})", unknown[0])


_REQUIRED = object()
