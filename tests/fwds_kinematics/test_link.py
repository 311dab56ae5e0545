"""The link model: each impairment does what it says, counted on seeded streams, and the same
outcome whether a stream is sent at once or message by message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwds_kinematics.errors import ConfigError
from fwds_kinematics.link import (
    SPLITMIX_GAMMA,
    Bursts,
    Fate,
    InFlight,
    Jitter,
    JitterKind,
    Link,
    LinkSpec,
    Outcome,
    deliver_all,
    draws,
    splitmix64,
)

DT = 0.01
COUNT = 5_000
SENT = [k * DT for k in range(COUNT)]


def _within_binomial(hits: int, count: int, p: float, sigmas: float = 5.0) -> bool:
    """``hits`` of ``count`` trials of probability ``p`` within ``sigmas`` standard deviations."""
    return abs(hits - count * p) <= sigmas * math.sqrt(count * p * (1.0 - p))


def _outcomes(spec: LinkSpec, sent: list[float] = SENT) -> list[Outcome]:
    link = Link(spec)
    return [link.send(t) for t in sent]


def test_a_perfect_link_delivers_every_message_once_at_once_in_order() -> None:
    spec = LinkSpec(seed=3)
    assert spec.perfect
    delivered = deliver_all(spec, SENT[:500])
    assert [(d.index, d.arrival, d.copy, d.corrupted) for d in delivered] == [
        (k, k * DT, 0, False) for k in range(500)]
    assert [d.step(DT) for d in delivered] == list(range(500))


def test_thirty_percent_loss_over_five_thousand_messages_is_within_the_binomial_bounds() -> None:
    link = Link(LinkSpec(loss=0.3, seed=1))
    delivered = [d for t in SENT for d in link.send(t).deliveries]
    lost = COUNT - len(delivered)
    assert _within_binomial(lost, COUNT, 0.3)
    assert link.fates[Fate.LOST] == lost and link.fates[Fate.DELIVERED] == len(delivered)


def test_a_150_ms_delay_makes_every_message_150_ms_old_and_15_steps_late() -> None:
    delivered = deliver_all(LinkSpec(delay=0.15), SENT[:1000])
    assert all(d.arrival == pytest.approx(d.index * DT + 0.15, abs=1e-12) for d in delivered)
    assert [d.step(DT) for d in delivered] == [k + 15 for k in range(1000)]


@pytest.mark.parametrize(("kind", "mean"), [
    (JitterKind.UNIFORM, 0.5), (JitterKind.NORMAL, math.sqrt(2.0 / math.pi)),
    (JitterKind.EXPONENTIAL, 1.0)])
def test_jitter_draws_have_their_distributions_mean_and_stay_within_the_bound(
        kind: JitterKind, mean: float) -> None:
    scale = 0.02
    extra = np.array([d.arrival - d.index * DT for d in deliver_all(
        LinkSpec(jitter=Jitter(kind, scale, bound=1.0), seed=5), SENT)])
    assert extra.min() >= 0.0 and extra.max() <= 1.0
    assert extra.mean() == pytest.approx(mean * scale, rel=0.05)
    bounded = np.array([d.arrival - d.index * DT for d in deliver_all(
        LinkSpec(jitter=Jitter(kind, scale, bound=0.01), seed=5), SENT)])
    assert bounded.max() <= 0.01 + 1e-12


def test_burst_loss_loses_the_chains_bad_share_in_runs_of_mean_length_one_over_r() -> None:
    bursts = Bursts(p=0.02, r=0.25)
    fates = [o.fate for o in _outcomes(LinkSpec(bursts=bursts, seed=9), SENT * 3)]
    lost = np.array([f is Fate.LOST for f in fates])
    assert lost.mean() == pytest.approx(bursts.bad_fraction, rel=0.15)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.astype(int), [0]))))
    runs = edges[1::2] - edges[::2]
    assert runs.mean() == pytest.approx(1.0 / bursts.r, rel=0.15)
    # Independent loss of the same rate comes in far shorter runs.
    alone = np.array([o.fate is Fate.LOST for o in _outcomes(
        LinkSpec(loss=bursts.bad_fraction, seed=9), SENT * 3)])
    edges = np.flatnonzero(np.diff(np.concatenate(([0], alone.astype(int), [0]))))
    assert (edges[1::2] - edges[::2]).mean() < 1.5


def test_a_duplicated_message_arrives_twice_each_copy_with_its_own_jitter() -> None:
    outcomes = _outcomes(LinkSpec(duplicate=0.2, jitter=Jitter(JitterKind.UNIFORM, 0.01, 0.01),
                                  seed=2))
    twice = [o for o in outcomes if o.duplicated]
    assert _within_binomial(len(twice), COUNT, 0.2)
    assert all([d.copy for d in o.deliveries] == [0, 1] for o in twice)
    assert all(len({d.index for d in o.deliveries}) == 1 for o in twice)
    assert any(o.deliveries[0].arrival != o.deliveries[1].arrival for o in twice)


def test_a_held_back_message_arrives_late_and_is_overtaken() -> None:
    spec = LinkSpec(reorder=0.1, reorder_delay=0.05, seed=4)
    outcomes = _outcomes(spec)
    held = [o for o in outcomes if o.held_back]
    assert _within_binomial(len(held), COUNT, 0.1)
    assert all(o.deliveries[0].arrival == pytest.approx(o.deliveries[0].index * DT + 0.05)
               for o in held)
    order = [d.index for d in deliver_all(spec, SENT)]
    assert order != sorted(order)
    assert sorted(order) == list(range(COUNT))


def test_corruption_damages_a_share_of_messages_both_copies_alike() -> None:
    outcomes = _outcomes(LinkSpec(corrupt=0.25, duplicate=0.5, seed=8))
    corrupted = [o for o in outcomes if o.deliveries[0].corrupted]
    assert _within_binomial(len(corrupted), COUNT, 0.25)
    assert all(len({(d.corrupted, d.damage) for d in o.deliveries}) == 1 for o in outcomes)
    assert len({o.deliveries[0].damage for o in corrupted}) > len(corrupted) // 2


def test_nothing_sent_or_due_during_an_outage_arrives_and_all_else_does() -> None:
    spec = LinkSpec(delay=0.1, outages=((2.0, 4.0), (30.0, 30.5)), seed=6)
    link = Link(spec)
    delivered = {d.index: d for t in SENT for d in link.send(t).deliveries}
    assert not [d for d in delivered.values() if spec.down(d.arrival) or spec.down(d.index * DT)]
    # Clear of each window by a margin (sent 0.1 s before it arrives in it): all delivered.
    clear = [k for k, t in enumerate(SENT)
             if not any(start - 0.1 - 1e-6 <= t <= end + 1e-6 for start, end in spec.outages)]
    assert set(clear) <= set(delivered)
    assert link.fates[Fate.OUTAGE] == COUNT - len(delivered) > 260


def test_one_call_for_the_stream_equals_one_message_at_a_time_and_the_seed_decides() -> None:
    spec = LinkSpec(delay=0.02, jitter=Jitter(JitterKind.NORMAL, 0.01, 0.05), loss=0.1,
                    bursts=Bursts(0.05, 0.3), duplicate=0.05, reorder=0.05,
                    reorder_delay=0.03, corrupt=0.05, outages=((10.0, 11.0),), seed=11)
    at_once = deliver_all(spec, SENT)
    link = Link(spec)
    one_by_one = sorted((d for t in SENT for d in link.send(t).deliveries),
                        key=lambda d: (d.arrival, d.index, d.copy))
    assert at_once == one_by_one
    assert deliver_all(spec, SENT) == at_once
    assert deliver_all(LinkSpec(**{**vars(spec), "seed": 12}), SENT) != at_once
    assert deliver_all(spec, SENT, stream=1) != at_once  # another follower's link


def test_switching_on_a_delay_or_jitter_keeps_which_messages_are_lost() -> None:
    lossy = LinkSpec(loss=0.2, bursts=Bursts(0.01, 0.2), seed=13)
    delayed = LinkSpec(**{**vars(lossy), "delay": 0.3,
                          "jitter": Jitter(JitterKind.EXPONENTIAL, 0.02, 0.2)})
    assert ([o.fate for o in _outcomes(lossy)] == [o.fate for o in _outcomes(delayed)])


@pytest.mark.parametrize(("changes", "field"), [
    ({"loss": 1.5}, "loss"), ({"duplicate": -0.1}, "duplicate"), ({"delay": -1.0}, "delay"),
    ({"delay": math.inf}, "delay"), ({"reorder_delay": math.nan}, "reorder_delay"),
    ({"outages": ((3.0, 2.0),)}, "outages[0]"), ({"seed": -1}, "seed")])
def test_an_impossible_value_is_refused_naming_its_field(changes: dict[str, object],
                                                          field: str) -> None:
    with pytest.raises(ConfigError) as caught:
        LinkSpec(**changes)  # type: ignore[arg-type]
    assert caught.value.field == field


def test_impossible_jitter_and_burst_parameters_are_refused_naming_their_field() -> None:
    with pytest.raises(ConfigError, match=r"jitter\.scale"):
        Jitter(JitterKind.UNIFORM, -0.01, 0.1)
    with pytest.raises(ConfigError, match=r"bursts\.p"):
        Bursts(p=2.0, r=0.5)


def test_the_draws_are_splitmix64_so_a_seed_means_the_same_on_every_machine() -> None:
    # SplitMix64's published sequence from state 0, then the keyed draws are that generator's.
    assert [splitmix64((j * SPLITMIX_GAMMA) & (2**64 - 1)) for j in (1, 2, 3)] == [
        0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    first = draws(7, 1, 42, 3)
    assert draws(7, 1, 42, 5)[:3] == first
    assert len({*first, *draws(7, 1, 43, 3), *draws(7, 2, 42, 3), *draws(8, 1, 42, 3)}) == 12


def test_copies_in_flight_come_out_by_step_in_the_order_they_arrive() -> None:
    spec = LinkSpec(delay=0.02, jitter=Jitter(JitterKind.UNIFORM, 0.05, 0.05), duplicate=0.3,
                    reorder=0.2, reorder_delay=0.04, seed=5)
    link, in_flight = Link(spec), InFlight(DT)
    taken = []
    for k in range(500):
        in_flight.put(link.send(k * DT))
        due = in_flight.due(k)
        assert all(copy.step(DT) <= k for copy in due)
        taken += due
    taken += in_flight.due(10**9)
    assert len(in_flight) == 0
    # The whole stream's copies, in arrival order; no copy left behind or taken twice.
    assert taken == deliver_all(spec, [k * DT for k in range(500)])
