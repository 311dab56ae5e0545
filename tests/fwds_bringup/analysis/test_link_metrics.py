"""metrics.json's ``link`` entry of a follower on an impaired link (and ``command_link`` on an
impaired command link): counted from both sides of the bag, equal to what the batch
simulator's link did, the same from fwds sim and fwds report, and valid against the schema."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.analysis.metrics import compute_metrics, posture_ages, slot_errors
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.cli import main
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_bringup.verbs.common import EXIT_OK
from fwds_kinematics.batch import SimResult, simulate
from fwds_kinematics.formation import target_point
from fwds_kinematics.link import COMMAND_STREAMS, Fate, Link, LinkSpec
from tests.support.metrics_support import valid_document

SPEC = LinkSpec(delay=0.04, loss=0.2, duplicate=0.1, reorder=0.1, reorder_delay=0.05,
                corrupt=0.05, outages=((3.0, 4.0),), seed=21)


SPEC_YAML = ("{delay: 0.04, loss: 0.2, duplicate: 0.1, reorder: {probability: 0.1, delay: 0.05},"
             " corrupt: {probability: 0.05, kind: nan}, outages: [[3.0, 4.0]], seed: 21}")


def with_links(duration: float, links: str) -> Scenario:
    """The default scenario cut to ``duration`` s with the ``links:`` section ``links``: the
    bag carries the links that ran, as a run's does."""
    text = resolve("default").read_text().replace("duration: 40.0", f"duration: {duration}")
    return parse_scenario(f"{text}links: {links}\n", "with_links.yaml")


def simulated_bag(scenario: Scenario, bag: Path) -> SimResult:
    result = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    write_sim_bag(result, scenario.formation, scenario.name, scenario.text, bag)
    return result


@pytest.fixture(scope="module")
def impaired(tmp_path_factory: pytest.TempPathFactory) -> tuple[SimResult, Path]:
    scenario = with_links(6.0, f"{{followers: {{follower1: {{posture: {SPEC_YAML}}}}}}}")
    assert scenario.links.of("follower1") == SPEC
    bag = tmp_path_factory.mktemp("link_metrics") / "bag"
    return simulated_bag(scenario, bag), bag


def test_the_counts_are_what_the_link_did(impaired: tuple[SimResult, Path]) -> None:
    result, bag = impaired
    entry = compute_metrics(read_run(bag))["followers"]["follower1"]["link"]
    samples = len(result.time)
    link = Link(SPEC, stream=0)  # follower1 is the scenario's first follower: stream 0
    outcomes = [link.send(k * 0.01) for k in range(samples)]
    copies = [d for o in outcomes for d in o.deliveries if d.step(0.01) < samples]
    assert entry["sent"] == samples
    assert entry["delivered"] == len(copies)
    assert entry["rejected"] == sum(d.corrupted for d in copies)
    assert entry["lost"] == link.fates[Fate.LOST] + link.fates[Fate.OUTAGE]
    # Due after the last sample: sent at most the delay, reordering and jitter before it.
    assert 0 < entry["in_flight"] == samples - len({d.index for d in copies}) - entry["lost"]
    assert entry["duplicated"] == len(copies) - len({d.index for d in copies}) > 0
    assert entry["reordered"] > 0
    # Stale from 0.5 s after the last posture before the 1 s outage to the first after it.
    assert 0.5 < entry["stale_time_s"] < 0.75


def test_the_posture_ages_are_those_the_simulated_follower_used(
        impaired: tuple[SimResult, Path]) -> None:
    result, bag = impaired
    run = read_run(bag)
    trace = result.followers[0].link
    assert trace is not None
    np.testing.assert_allclose(posture_ages(run.followers["follower1"], run.links["follower1"]),
                               trace.age, atol=1e-9)
    entry = compute_metrics(run)["followers"]["follower1"]["link"]
    assert entry["posture_age_max_s"] == pytest.approx(np.nanmax(trace.age), abs=1e-9)
    assert "link" not in compute_metrics(run)["followers"]["follower2"]  # a perfect link


def test_fwds_sim_and_fwds_report_write_the_same_valid_link_metrics(tmp_path: Path) -> None:
    text = resolve("default").read_text().replace("duration: 40.0", "duration: 3.0")
    scenario = tmp_path / "lossy.yaml"
    scenario.write_text(text + "links: {posture: {loss: 0.3, duplicate: 0.1, seed: 2}}\n")
    assert main(["sim", str(scenario), "--out", str(tmp_path / "run"), "--no-figures"]) == (
        EXIT_OK)
    assert main(["report", str(tmp_path / "run" / "bag"), "--out", str(tmp_path / "report"),
                 "--no-figures"]) == EXIT_OK
    written = valid_document(tmp_path / "run" / "metrics.json")
    assert written == valid_document(tmp_path / "report" / "metrics.json")
    assert set(written["followers"]["follower2"]["link"]) >= {"sent", "lost", "stale_time_s"}


def test_a_lossless_delayed_link_loses_nothing_and_has_its_last_postures_in_flight(
        tmp_path: Path) -> None:
    simulated_bag(with_links(3.0, "{followers: {follower1: {posture: {delay: 0.12}}}}"),
                  tmp_path / "bag")
    entry = compute_metrics(read_run(tmp_path / "bag"))["followers"]["follower1"]["link"]
    # Sent at 2.89 s and after: due after the last sample, 3.00 s.
    assert (entry["lost"], entry["in_flight"], entry["delivered"]) == (0, 12, 301 - 12)


def test_the_slot_error_is_the_distance_from_the_slot_of_where_the_leader_really_is(
        impaired: tuple[SimResult, Path]) -> None:
    result, bag = impaired
    run = read_run(bag)
    scenario = run.scenario
    assert scenario is not None
    slot = scenario.formation.followers[0].slot
    x, y = target_point(result.leader.posture, slot)
    car = result.followers[0].car.posture
    truth = np.hypot(car.x - x, car.y - y)
    found = slot_errors(run.robots["follower1"], run.robots[run.leader], slot)
    np.testing.assert_allclose(found, truth, atol=1e-9)
    entry = compute_metrics(run)["followers"]["follower1"]["link"]
    assert entry["max_slot_error_m"] == pytest.approx(float(truth.max()), abs=1e-9)
    assert entry["rms_slot_error_m"] == pytest.approx(float(np.sqrt(np.mean(truth**2))),
                                                      abs=1e-9)


def test_a_command_links_entry_counts_what_it_did_and_times_its_delay(tmp_path: Path) -> None:
    scenario = with_links(4.0, "{followers: {follower2: {command: {delay: 0.03, loss: 0.1, "
                               "duplicate: 0.1, corrupt: {probability: 0.05}, seed: 2}}}}")
    spec = scenario.links.command_of("follower2")
    result = simulated_bag(scenario, tmp_path / "bag")
    followers = compute_metrics(read_run(tmp_path / "bag"))["followers"]
    assert "command_link" not in followers["follower1"] and "link" not in followers["follower2"]
    entry = followers["follower2"]["command_link"]
    samples = len(result.time)
    link = Link(spec, stream=COMMAND_STREAMS + 1)  # follower2's command link
    outcomes = [link.send(k * 0.01) for k in range(samples)]
    copies = [d for o in outcomes for d in o.deliveries if d.step(0.01) < samples]
    assert (entry["sent"], entry["delivered"]) == (samples, len(copies))
    assert entry["rejected"] == sum(d.corrupted for d in copies) > 0
    assert entry["duplicated"] == len(copies) - len({d.index for d in copies}) > 0
    assert entry["lost"] == link.fates[Fate.LOST] > 0
    late = [o for o in outcomes if o.deliveries
            and min(d.step(0.01) for d in o.deliveries) >= samples]
    assert entry["in_flight"] == len(late) == samples - len({d.index for d in copies}) - (
        entry["lost"])
    assert entry["delay_p50_s"] == pytest.approx(0.03, abs=1e-9)
