"""The protocol floor's stand-ins (benchmarks/protocol_floor.py) speak the nodes' protocol: a
short default run steps to its end over DDS, so the benchmark cannot fall behind the graph."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.bringup_support import short_scenario

ROOT = Path(__file__).resolve().parents[2]
# In a process of its own: floor_rate sets up rclpy and the run's DDS environment there.
_FLOOR = """
import sys
from pathlib import Path
sys.path.insert(0, str(Path(sys.argv[1]) / "benchmarks"))
from protocol_floor import floor_rate
from fwds_bringup.scenario.scenario import load_scenario
print(floor_rate(load_scenario(Path(sys.argv[2])), Path(sys.argv[3])))
"""


@pytest.mark.dds
@pytest.mark.timeout(180)
def test_the_stand_ins_step_a_short_default_run_to_its_end(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "default", 0.3)
    folder = tmp_path / "floor"
    folder.mkdir()
    done = subprocess.run([sys.executable, "-c", _FLOOR, str(ROOT), str(scenario), str(folder)],
                          capture_output=True, text=True, timeout=150, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert float(done.stdout.split()[-1]) > 0.0  # steps/s over the whole run
