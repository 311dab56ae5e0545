"""A run's output directory (``--out``): where ``fwds sim`` and ``fwds run`` put ``bag/``."""

from __future__ import annotations

import shutil
from pathlib import Path

from fwds_kinematics.errors import ConfigError


def prepare(out: Path, overwrite: bool) -> None:
    """Make ``out``; refuse to write over an earlier run's bag unless told to."""
    bag = out / "bag"
    if bag.exists():
        if not overwrite:
            raise ConfigError(str(out), "--out", "a directory without a bag (or --overwrite)",
                              str(bag))
        shutil.rmtree(bag)
    out.mkdir(parents=True, exist_ok=True)
