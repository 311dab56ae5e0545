"""Studies at scale (``fwds sweep``): a spec's cases over any scenario fields and controllers,
run on the batch engine in chunks, one Parquet row per case. Imports scenario, analysis and
fwds_kinematics; pyarrow when rows are written.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.sweep.runner import SweepOptions, SweepResult, sweep
    from fwds_bringup.sweep.spec import Case, SweepSpec, load_spec

_EXPORTS = {
    "Case": "fwds_bringup.sweep.spec",
    "SweepSpec": "fwds_bringup.sweep.spec",
    "load_spec": "fwds_bringup.sweep.spec",
    "SweepOptions": "fwds_bringup.sweep.runner",
    "SweepResult": "fwds_bringup.sweep.runner",
    "sweep": "fwds_bringup.sweep.runner",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["Case", "SweepOptions", "SweepResult", "SweepSpec", "load_spec", "sweep"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
