"""The batch simulator with impaired leader-posture links: a perfect link changes nothing; a
delay makes every used posture that old; an outage is stale input, a stop and a resume;
corrupted, duplicated and overtaken copies never reach the law. Over a command link the car
applies the newest command arrived, and stops on its command timeout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import InitialState, SimResult, simulate
from fwds_kinematics.compiled.engine import Engine, run
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader_input import COMMAND_TIMEOUT, STALE_TIMEOUT
from fwds_kinematics.link import Jitter, JitterKind, Links, LinkSpec
from fwds_kinematics.state import Posture
from tests.support.bringup_support import assert_same_tree


def _default(seconds: float) -> Scenario:
    return load_scenario(resolve("default")).with_duration(seconds)


def _run(scenario: Scenario, spec: LinkSpec) -> SimResult:
    links = Links({f.name: spec for f in scenario.formation.followers})
    return simulate(scenario.formation, scenario.initial, scenario.timing, links)


def test_a_perfect_link_is_the_loop_without_links_bit_for_bit() -> None:
    s = _default(3.0)
    plain = simulate(s.formation, s.initial, s.timing)
    assert_same_tree(_run(s, LinkSpec(seed=5)), plain)
    assert all(f.link is None for f in plain.followers)


def test_a_150_ms_delay_makes_every_used_posture_150_ms_old_and_the_formation_holds() -> None:
    s = _default(8.0)
    result = _run(s, LinkSpec(delay=0.15))
    for follower in result.followers:
        link = follower.link
        assert link is not None
        assert np.all(np.isnan(link.age[:15]))  # nothing has arrived yet
        np.testing.assert_allclose(link.age[15:], 0.15, atol=1e-9)
        assert not link.stale[15:].any()
        assert follower.position_error[-1] < 0.05


def test_a_2_s_outage_is_stale_input_within_the_deadline_a_stop_and_a_re_convergence() -> None:
    s = _default(12.0)
    dt = s.timing.dt
    result = _run(s, LinkSpec(outages=((4.0, 6.0),)))
    t = result.time
    for follower in result.followers:
        link = follower.link
        assert link is not None
        first = t[np.argmax(link.stale)]
        assert 4.0 + STALE_TIMEOUT - dt <= first <= 4.0 + STALE_TIMEOUT + dt
        stale_span = (t >= first) & (t < 6.0)
        assert link.stale[stale_span].all() and not link.stale[t > 6.1].any()
        stopped = (t > first + 1.0) & (t < 6.0)  # braking from <= top speed takes <= 1 s
        assert np.all(follower.car.command.nu[stopped] == 0.0)
        assert np.all(follower.car.command.omega[stopped] == 0.0)
        assert follower.position_error[-1] < 0.05


def test_corrupted_copies_are_all_refused_so_an_all_corrupt_link_never_starts_the_law() -> None:
    s = _default(2.0)
    result = _run(s, LinkSpec(corrupt=1.0, duplicate=0.5, seed=2))
    for follower in result.followers:
        link = follower.link
        assert link is not None and link.stale.all()
        assert link.corrupted[-1] >= len(result.time)  # every copy, duplicates too
        assert np.isnan(follower.position_error).all()
        assert np.all(follower.car.command.nu == 0.0)


def test_duplicates_and_overtaken_copies_are_counted_and_the_used_stamp_never_goes_back() -> None:
    s = _default(10.0)
    spec = LinkSpec(duplicate=0.3, reorder=0.2, reorder_delay=0.05,
                    jitter=Jitter(JitterKind.UNIFORM, 0.02, 0.02), seed=4)
    result = _run(s, spec)
    for follower in result.followers:
        link = follower.link
        assert link is not None
        assert link.duplicates[-1] > 100 and link.out_of_order[-1] > 100
        used = result.time - link.age
        known = ~np.isnan(used)
        assert np.all(np.diff(used[known]) >= -1e-12)
        assert np.all(np.diff(link.duplicates) >= 0)


def test_a_vectorised_batch_runs_its_scenarios_through_the_same_link() -> None:
    s = _default(2.0)
    count = 3
    shifted = InitialState(s.initial.leader, tuple(
        Posture.of(p.x + np.linspace(-0.2, 0.2, count), p.y, p.theta, p.phi)
        for p in s.initial.followers))
    spec = LinkSpec(delay=0.05, loss=0.3, seed=1)
    links = Links({f.name: spec for f in s.formation.followers})
    batch = simulate(s.formation, shifted, s.timing, links)
    one = simulate(s.formation, dataclasses.replace(shifted, followers=tuple(
        Posture.of(p.x[1], p.y[1], p.theta[1], p.phi[1]) for p in shifted.followers)), s.timing,
        links)
    np.testing.assert_array_equal(batch.followers[0].car.posture.x[:, 1],
                                  one.followers[0].car.posture.x)


def test_the_compiled_engine_hands_impaired_links_to_numpy_and_says_so() -> None:
    s = _default(1.0)
    links = Links({f.name: LinkSpec(delay=0.05) for f in s.formation.followers})
    told: list[str] = []
    result = run(Engine.NUMBA, s.formation, s.initial, s.timing, told.append, links)
    assert told and "no link model" in told[0]
    assert_same_tree(result, simulate(s.formation, s.initial, s.timing, links))


@pytest.mark.parametrize("spec", [LinkSpec(), LinkSpec(delay=0.1)])
def test_every_follower_named_in_links_gets_its_own_and_the_others_a_perfect_one(
        spec: LinkSpec) -> None:
    s = _default(1.0)
    result = simulate(s.formation, s.initial, s.timing,
                      Links({s.formation.followers[0].name: spec}))
    assert (result.followers[0].link is None) == spec.perfect
    assert result.followers[1].link is None


def _commanded(scenario: Scenario, spec: LinkSpec) -> SimResult:
    links = Links(command={f.name: spec for f in scenario.formation.followers})
    return simulate(scenario.formation, scenario.initial, scenario.timing, links)


def test_over_a_delayed_command_link_the_car_applies_each_command_when_it_arrives() -> None:
    s = _default(4.0)
    dt = s.timing.dt
    result = _commanded(s, LinkSpec(delay=0.05))
    for follower, spec in zip(result.followers, s.formation.followers, strict=True):
        link, sent = follower.command_link, follower.sent_command
        assert link is not None and sent is not None and follower.link is None
        np.testing.assert_allclose(link.age[5:], 0.05, atol=1e-9)
        car = follower.car
        assert np.all(car.command.nu[:5] == 0.0)  # nothing has arrived: the car stands
        for k in range(5, len(result.time) - 1):
            # State k advanced under the command sent at step k - 5, after the car's limits.
            posture = Posture(*(getattr(car.posture, f)[k] for f in ("x", "y", "theta", "phi")))
            expected = advance(spec.robot, posture, type(sent)(sent.nu[k - 5],
                                                               sent.omega[k - 5]), dt)
            assert float(car.command.nu[k]) == float(expected.applied.nu)
            assert float(car.posture.x[k + 1]) == float(expected.posture.x)


def test_a_followers_posture_and_command_links_draw_apart_under_one_spec() -> None:
    s = _default(2.0)
    spec = LinkSpec(loss=0.5, seed=3)
    both = {f.name: spec for f in s.formation.followers}
    result = simulate(s.formation, s.initial, s.timing, Links(both, command=both))
    for follower in result.followers:
        assert follower.link is not None and follower.command_link is not None
        postures = {d.index for d in follower.link.deliveries}
        commands = {d.index for d in follower.command_link.deliveries}
        assert postures != commands


def test_a_command_outage_stops_the_car_after_its_timeout_and_it_drives_again_after() -> None:
    s = _default(8.0)
    dt = s.timing.dt
    result = _commanded(s, LinkSpec(outages=((3.0, 4.0),)))
    t = result.time
    for follower in result.followers:
        link = follower.command_link
        assert link is not None
        first = t[np.argmax(link.stale)]
        assert 3.0 + COMMAND_TIMEOUT - dt <= first <= 3.0 + COMMAND_TIMEOUT + dt
        stopped = link.stale
        assert np.all(follower.car.command.nu[stopped] == 0.0)
        assert not link.stale[t > 4.05].any()
        assert follower.position_error[-1] < 0.05
