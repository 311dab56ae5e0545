"""The scenarios shipped with the package, found by name, or any scenario file by path."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fwds_kinematics.errors import ConfigError


def shipped_names() -> list[str]:
    """Names of the shipped scenarios (file stems)."""
    folder = resources.files("fwds_bringup.scenario") / "shipped"
    return sorted(Path(entry.name).stem for entry in folder.iterdir()
                  if entry.name.endswith(".yaml"))


def resolve(argument: str) -> Path:
    """A scenario file: ``argument`` itself if it is a file, else the shipped one of that name."""
    path = Path(argument)
    if path.is_file():
        return path
    shipped = resources.files("fwds_bringup.scenario") / "shipped" / f"{argument}.yaml"
    if shipped.is_file():
        return Path(str(shipped))
    raise ConfigError(argument, "SCENARIO",
                      f"a scenario file or a shipped name ({', '.join(shipped_names())})",
                      argument)
