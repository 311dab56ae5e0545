"""numpy's SIMD dispatch levels on this CPU, for running the engine-equality tests at each.

numpy picks, per function, the highest dispatch target the CPU has (on x86-64: X86_V3 is AVX2,
X86_V4 and AVX512_* are AVX-512); its sine and cosine round differently at each, while the
compiled kernels call libm. ``NPY_DISABLE_CPU_FEATURES`` set to a target and every target
above it makes numpy use the next one down. ``python -m tests.support.dispatch`` prints one
line per lower level this CPU allows, highest first: the targets to disable for it (nothing
when numpy already runs at its baseline).
"""

from __future__ import annotations

import importlib

# numpy's own record of its build's targets and of what this CPU has (numpy.show_runtime
# prints the same).
_UMATH = importlib.import_module("numpy._core._multiarray_umath")
_BASELINE: list[str] = _UMATH.__cpu_baseline__
_DISPATCH: list[str] = _UMATH.__cpu_dispatch__
_FEATURES: dict[str, bool] = _UMATH.__cpu_features__


def dispatched() -> list[str]:
    """The dispatch targets numpy was built with that this CPU has and that are enabled, in
    numpy's order (lowest first)."""
    return [target for target in _DISPATCH if _FEATURES.get(target)]


def lower_levels() -> list[list[str]]:
    """For each lower level the CPU allows, highest first, the targets to disable for it."""
    targets = dispatched()
    return [targets[i:] for i in range(len(targets) - 1, -1, -1)]


def describe() -> str:
    """This process's level: the highest enabled target, or the baseline."""
    targets = dispatched()
    return targets[-1] if targets else f"baseline ({' '.join(_BASELINE)})"


if __name__ == "__main__":
    for level in lower_levels():
        print(" ".join(level))
