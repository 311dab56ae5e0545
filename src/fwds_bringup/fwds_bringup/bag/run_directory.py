"""A run's output directory (``--out``) and the one place its layout is named: what ``fwds
sim``, ``fwds run``, ``fwds base-station``, ``fwds recontrol`` and the analysis put where."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from fwds_kinematics.errors import ConfigError

__all__ = ["RunDirectory"]


@dataclass(frozen=True)
class RunDirectory:
    """``root`` and the run's files in it."""

    root: Path

    @property
    def bag(self) -> Path:
        """The rosbag2 recording."""
        return self.root / "bag"

    @property
    def metrics(self) -> Path:
        """metrics.json (docs/metrics.schema.json)."""
        return self.root / "metrics.json"

    @property
    def comparison(self) -> Path:
        """``fwds recontrol``'s comparison.json."""
        return self.root / "comparison.json"

    @property
    def scenario(self) -> Path:
        """The scenario as run, written before the start (the bag gets it only when it
        closes, so a run killed before then keeps it here)."""
        return self.root / "scenario.yaml"

    @property
    def params(self) -> Path:
        """Each node's ROS params file."""
        return self.root / "params"

    @property
    def logs(self) -> Path:
        """Each process's output."""
        return self.root / "logs"

    @property
    def base_station(self) -> Path:
        """A dry run's: where the base station it plans records its run."""
        return self.root / "run"

    @property
    def hosts(self) -> Path:
        """Each host's Fast DDS profile, across hosts."""
        return self.root / "hosts"

    def log(self, process: str) -> Path:
        """The output of ``process`` (a node, or a process hosting several)."""
        return self.logs / f"{process}.log"

    @staticmethod
    def of_bag(bag: Path) -> RunDirectory:
        """The run directory a bag directory is the recording of (its parent)."""
        return RunDirectory(bag.parent)

    def prepare(self, overwrite: bool) -> None:
        """Make the directory; refuse to write over an earlier run's bag unless told to."""
        if self.bag.exists():
            if not overwrite:
                raise ConfigError(str(self.root), "--out", "a directory without a bag (or "
                                  "--overwrite)", str(self.bag))
            shutil.rmtree(self.bag)
        self.root.mkdir(parents=True, exist_ok=True)

    def clear_outputs(self, *results: Path) -> None:
        """Remove what an earlier run left that must not pass for this one's: its ``results``,
        params files and logs."""
        for result in results:
            result.unlink(missing_ok=True)
        for folder in (self.params, self.logs):
            shutil.rmtree(folder, ignore_errors=True)
