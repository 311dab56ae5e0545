"""Choosing and starting a batch simulator: :func:`start` forks the simulation and hands back
exactly :func:`run`'s result, or what it raised, or says that its process died."""

from __future__ import annotations

import os
import threading

import pytest

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.compiled import engine
from fwds_kinematics.compiled.engine import Engine, SimulationProcessError, run, start
from fwds_kinematics.link import Links, LinkSpec
from tests.support.bringup_support import assert_same_tree


def _scenario() -> Scenario:
    return load_scenario(resolve("default")).with_duration(0.5)


def test_a_started_simulation_gives_exactly_what_running_it_here_gives() -> None:
    s = _scenario()
    here = run(Engine.NUMPY, s.formation, s.initial, s.timing)
    assert_same_tree(start(Engine.NUMPY, s.formation, s.initial, s.timing)(), here)


def test_it_runs_in_another_process(monkeypatch: pytest.MonkeyPatch) -> None:
    s, parent = _scenario(), os.getpid()
    real_run = engine.run

    def elsewhere(*args: object) -> object:
        if os.getpid() == parent:
            pytest.fail("ran in the caller")
        return real_run(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(engine, "run", elsewhere)
    start(Engine.NUMPY, s.formation, s.initial, s.timing)()


def test_what_the_simulation_raises_is_raised_by_the_wait(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def fails(*_: object) -> None:
        raise ValueError("no such formation")

    monkeypatch.setattr(engine, "run", fails)
    s = _scenario()
    wait = start(Engine.NUMPY, s.formation, s.initial, s.timing)
    with pytest.raises(ValueError, match="no such formation"):
        wait()


def test_a_simulation_process_that_dies_is_reported_with_its_exit_code(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(engine, "run", lambda *_: os._exit(3))
    s = _scenario()
    with pytest.raises(SimulationProcessError, match="exit code 3"):
        start(Engine.NUMPY, s.formation, s.initial, s.timing)()


def test_with_another_thread_running_it_simulates_here_since_forking_is_unsafe(
        monkeypatch: pytest.MonkeyPatch) -> None:
    ran_in: list[int] = []
    real_run = engine.run

    def recorded(*args: object) -> object:
        ran_in.append(os.getpid())
        return real_run(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(engine, "run", recorded)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        s = _scenario()
        start(Engine.NUMPY, s.formation, s.initial, s.timing)()
    finally:
        stop.set()
        other.join()
    assert ran_in == [os.getpid()]


def test_what_the_forked_simulation_notices_is_told_in_the_caller() -> None:
    s = _scenario()
    links = Links({f.name: LinkSpec(delay=0.02) for f in s.formation.followers})
    told: list[str] = []
    start(Engine.NUMBA, s.formation, s.initial, s.timing, told.append, links)()
    assert len(told) == 1 and "running on numpy" in told[0]
