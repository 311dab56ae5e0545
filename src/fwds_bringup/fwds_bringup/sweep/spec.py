"""A sweep's specification (``fwds sweep SPEC.yaml``), validated, and its cases.

Layout::

    scenario: default              # a shipped name, or a file (relative to the spec)
    controllers: [front_point, cascade]   # each case on each (default: the scenario's own)
    duration: 20.0                 # optional: timing.duration of every case (s)
    axes:                          # any scenario field by its dotted path
      robots.follower1.initial.x: {grid: [-3.0, 1.0, 9]}   # start, stop, count
      robots.follower1.initial.theta_deg: {list: [0, 45, 90]}
      controller.gains.k_y: {uniform: [1.0, 8.0]}          # sampled: see samples
    samples: {count: 50, method: latin, seed: 7}           # uniform or latin (hypercube)
    chunk: 200                     # cases per chunk (what a resume skips)

The cases are every combination of the grid and list axes, each with every sample of the
sampled axes (drawn together, seeded), each on every controller, in that order (the last
varies fastest). A path is set in the scenario document as written (its parent must exist; a
leaf it lacks is added) and every case is validated as a scenario is: a path whose parent is
not there, or a value the scenario refuses, is a :class:`ConfigError` naming the spec, the axis
and what was wrong, found before any case runs (each axis at its extremes).
"""

from __future__ import annotations

import copy
import functools
import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fwds_bringup.scenario.scenario import (
    SAFE_LOADER,
    Scenario,
    every_follower_on,
    parse_scenario,
)
from fwds_bringup.scenario.schema import Section
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.errors import ConfigError

GRID, LIST, UNIFORM = "grid", "list", "uniform"
AXIS_KINDS = (GRID, LIST, UNIFORM)
SAMPLING = ("uniform", "latin")
DEFAULT_CHUNK = 200
SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


@dataclass(frozen=True)
class Axis:
    """One swept field: its dotted ``path`` and either its ``values`` (grid or list) or the
    ``bounds`` it is sampled within."""

    path: str
    values: tuple[Any, ...] = ()
    bounds: tuple[float, float] | None = None


@dataclass(frozen=True)
class Case:
    """One run of the sweep: its index, each axis's value, and the controller."""

    index: int
    values: tuple[tuple[str, Any], ...]
    controller: str


@dataclass(frozen=True)
class SweepSpec:
    """A validated spec (see the module)."""

    source: str
    scenario_file: str
    """The base scenario file."""
    base_text: str
    controllers: tuple[str, ...]
    axes: tuple[Axis, ...]
    samples: int
    method: str
    seed: int
    chunk: int
    duration: float | None

    @functools.cached_property
    def _base_document(self) -> dict[str, Any]:
        document: dict[str, Any] = yaml.load(self.base_text, Loader=SAFE_LOADER)
        return document

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(axis.path for axis in self.axes)

    def cases(self) -> list[Case]:
        """Every case, in order (see the module)."""
        fixed = [a for a in self.axes if a.bounds is None]
        sampled = [a for a in self.axes if a.bounds is not None]
        draws = self._draws(sampled)
        found: list[Case] = []
        index = itertools.count()
        for point in itertools.product(*(a.values for a in fixed)):
            for draw in draws:
                values = dict(zip((a.path for a in fixed), point, strict=True))
                values.update(zip((a.path for a in sampled), draw, strict=True))
                for controller in self.controllers:
                    found.append(Case(next(index), tuple((p, values[p]) for p in self.paths),
                                      controller))
        return found

    def _draws(self, sampled: Sequence[Axis]) -> list[tuple[float, ...]]:
        if not sampled:
            return [()]
        if self.method == "latin":
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=len(sampled), seed=self.seed).random(self.samples)
        else:
            unit = np.random.default_rng(self.seed).random((self.samples, len(sampled)))
        low = np.array([a.bounds[0] for a in sampled if a.bounds is not None])
        high = np.array([a.bounds[1] for a in sampled if a.bounds is not None])
        return [tuple(float(v) for v in row) for row in low + unit * (high - low)]

    def document(self, case: Case) -> dict[str, Any]:
        """The scenario document of ``case``."""
        document: dict[str, Any] = copy.deepcopy(self._base_document)
        if self.duration is not None:
            document["timing"]["duration"] = self.duration
        if case.controller:
            every_follower_on(document, {"name": case.controller})
        for path, value in case.values:
            _set(document, path, value)
        return document

    def scenario(self, case: Case) -> Scenario:
        """``case`` as a validated scenario (a :class:`ConfigError` names what it refuses)."""
        text = yaml.dump(self.document(case), Dumper=SAFE_DUMPER, sort_keys=False)
        return parse_scenario(text, f"{self.source} (case {case.index})")


def _set(document: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` (dotted) in ``document``, adding the mappings on the way it lacks (the
    scenario's own validation refuses one it does not know); a ``KeyError`` naming the part
    that is a value, not a mapping."""
    *parents, leaf = path.split(".")
    node: Any = document
    for i, key in enumerate(parents):
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise KeyError(".".join(parents[:i + 1]))
    node[leaf] = value


def load_spec(path: Path) -> SweepSpec:
    """Read and validate the spec at ``path`` (see the module)."""
    source = str(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(source, "(file)", "a readable YAML file", error.strerror) from error
    except yaml.YAMLError as error:
        raise ConfigError(source, "(document)", "valid YAML", str(error)) from error
    root = Section(source, "", document)
    name = root.string("scenario")
    beside = path.parent / name
    scenario_file = beside if beside.is_file() else resolve(name)
    base_text = scenario_file.read_text(encoding="utf-8")
    base = parse_scenario(base_text, str(scenario_file))
    laws = tuple(law.value for law in ControllerName)
    controllers = tuple(str(c) for c in root.sequence("controllers", [""]))
    for i, law in enumerate(controllers):
        if law and law not in laws:
            raise root.error(f"controllers[{i}]", f"one of {', '.join(laws)}", law)
    axes_section = root.section("axes", {})
    paths = axes_section.keys()
    axes = tuple(_axis(axes_section.section(path), path) for path in paths)
    axes_section.close()
    sampling = root.section("samples", {})
    samples = int(sampling.number("count", 0 if all(a.bounds is None for a in axes) else 10,
                                  minimum=0))
    method = sampling.string("method", "uniform", choices=SAMPLING)
    seed = int(sampling.number("seed", 0, minimum=0))
    sampling.close()
    if any(a.bounds is not None for a in axes) and samples < 1:
        raise root.error("samples.count", "at least 1 for the sampled axes", samples)
    chunk = int(root.number("chunk", DEFAULT_CHUNK, positive=True))
    duration = root.number("duration", base.timing.duration, positive=True) if root.has(
        "duration") else None
    root.close()
    spec = SweepSpec(source, str(scenario_file), base_text, controllers, axes, samples, method,
                     seed, chunk, duration)
    _validate(spec)
    return spec


def _axis(section: Section, path: str) -> Axis:
    kinds = [kind for kind in AXIS_KINDS if section.has(kind)]
    if len(kinds) != 1:
        raise section.error("(kind)", "exactly one of grid, list, uniform", kinds or "none")
    values: list[Any] = section.sequence(kinds[0], [])
    section.close()
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if kinds[0] == GRID:
        if len(values) != 3 or not numbers or int(values[2]) != values[2] or values[2] < 1:
            raise section.error(GRID, "[start, stop, count] with a whole count >= 1", values)
        start, stop, count = float(values[0]), float(values[1]), int(values[2])
        return Axis(path, tuple(float(v) for v in np.linspace(start, stop, count)))
    if kinds[0] == LIST:
        if not values:
            raise section.error(LIST, "a non-empty list of values", values)
        return Axis(path, tuple(values))
    if len(values) != 2 or not numbers or not values[0] < values[1]:
        raise section.error(UNIFORM, "[low, high] with low < high", values)
    return Axis(path, bounds=(float(values[0]), float(values[1])))


def _extremes(spec: SweepSpec) -> Iterator[Case]:
    """A case per axis extreme (the others at their first value), on every controller."""
    first = {a.path: (a.values[0] if a.values else a.bounds[0] if a.bounds else None)
             for a in spec.axes}
    for axis in spec.axes:
        ends = (axis.values[0], axis.values[-1]) if axis.values else axis.bounds or ()
        for end in ends:
            values = {**first, axis.path: end}
            for controller in spec.controllers:
                yield Case(-1, tuple(values.items()), controller)
    if not spec.axes:
        for controller in spec.controllers:
            yield Case(-1, (), controller)


def _validate(spec: SweepSpec) -> None:
    """Every axis and controller at its extremes makes a valid scenario, or a
    :class:`ConfigError` naming the spec's field to blame."""
    for case in _extremes(spec):
        problem = _problem(spec, case)
        if problem is None:
            continue
        field, allowed, found = problem
        # The axis to blame is the one that fails alone, its others unset.
        culprit = next((f"axes.{path}" for path, value in case.values
                        if _problem(spec, Case(-1, ((path, value),), case.controller))),
                       "axes" if case.values else "controllers")
        raise ConfigError(spec.source, culprit, f"a value the scenario takes ({field}: "
                          f"{allowed})", found)


def _problem(spec: SweepSpec, case: Case) -> tuple[str, str, object] | None:
    """What the scenario refuses in ``case`` (field, allowed, found), if anything."""
    try:
        spec.scenario(case)
    except KeyError as error:
        return str(error.args[0]), "a mapping, not a value, on the way", error.args[0]
    except ConfigError as error:
        return error.field, error.allowed, error.found
    return None


def spec_document(spec: SweepSpec) -> dict[str, Any]:
    """The spec as run, for ``sweep.yaml``."""
    return copy.deepcopy({
        "scenario": spec.scenario_file, "controllers": list(spec.controllers),
        "duration": spec.duration, "chunk": spec.chunk,
        "samples": {"count": spec.samples, "method": spec.method, "seed": spec.seed},
        "axes": {a.path: ({"uniform": list(a.bounds)} if a.bounds is not None
                          else {"list": list(a.values)}) for a in spec.axes}})
