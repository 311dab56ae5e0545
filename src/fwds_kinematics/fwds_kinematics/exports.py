"""A package's front door: its public names, each loaded from its module on first use.

A package ``__init__`` lists what it exports (``name -> module``) and hands the table to
:func:`lazy`; ``from fwds_kinematics import Posture`` then imports ``fwds_kinematics.state``
only then. Importing a package so stays as cheap as before (``fwds info`` loads no numpy, ``fwds
--help`` no analysis), and its ``TYPE_CHECKING`` block says the same names to the type checker
(a test keeps the two equal).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def lazy(package: str, exports: Mapping[str, str]
         ) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``, whose ``exports`` map each public
    name to the module that defines it."""
    def getattr_(name: str) -> object:
        if name not in exports:
            msg = f"module {package!r} has no attribute {name!r}"
            raise AttributeError(msg)
        value = getattr(importlib.import_module(exports[name]), name)
        setattr(sys.modules[package], name, value)  # the next lookup is a plain one
        return value

    def dir_() -> list[str]:
        return sorted({*vars(sys.modules[package]), *exports})

    return getattr_, dir_
