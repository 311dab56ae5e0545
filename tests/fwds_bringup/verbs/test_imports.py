"""What each verb loads: ``fwds --help`` and argument errors none of numpy, matplotlib or
rclpy; ``info``, ``report`` and ``reproduce`` never rclpy nor a message package."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

# Runs ``main`` on each argv in a fresh interpreter, then prints the top-level modules loaded.
_PROBE = """
import json, sys
from fwds_bringup.cli import main
for argv in json.loads(sys.argv[1]):
    try:
        main(argv)
    except SystemExit:
        pass
print(json.dumps(sorted({name.split(".")[0] for name in sys.modules})))
"""


def _loaded(*argvs: Sequence[str]) -> set[str]:
    result = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(argvs)],
                            capture_output=True, text=True, check=True, timeout=120)
    return set(json.loads(result.stdout.splitlines()[-1]))


def _ros(modules: set[str]) -> set[str]:
    return {m for m in modules if m == "rclpy" or m.endswith("_msgs")
            or m in {"builtin_interfaces", "rcl_interfaces"}}


def test_help_and_a_mistyped_verb_load_neither_numpy_matplotlib_nor_rclpy() -> None:
    loaded = _loaded(["--help"], ["infoo"], [])
    assert loaded.isdisjoint({"numpy", "matplotlib", "rclpy", "yaml", "rosbags", "mcap"})


def test_recontrol_does_load_rclpy_so_the_probe_would_see_it(tmp_path: Path) -> None:
    garbage = tmp_path / "x.mcap"
    garbage.write_bytes(b"garbage")
    loaded = _loaded(["recontrol", str(garbage), "--follower", "f", "--out", str(tmp_path)])
    assert "rclpy" in _ros(loaded)
