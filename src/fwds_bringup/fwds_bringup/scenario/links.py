"""A scenario's ``links:`` section: each follower's leader-posture link and command link
(controller to car; each a :class:`fwds_kinematics.link.LinkSpec`), validated like the rest
of the file::

    links:
      posture:                      # every follower's link; default: a perfect one
        delay: 0.1                  # s, >= 0
        jitter: {kind: normal, scale: 0.01, bound: 0.05}   # uniform | normal | exponential
        loss: 0.05                  # independent, [0, 1]
        bursts: {p: 0.01, r: 0.2, loss_good: 0.0, loss_bad: 1.0}   # Gilbert-Elliott
        duplicate: 0.01
        reorder: {probability: 0.05, delay: 0.03}
        corrupt: {probability: 0.01, kind: nan}             # nan | bits
        outages: [[10.0, 12.0]]     # [t_start, t_end] windows (s): nothing passes
        seed: 1
      command: {delay: 0.02}        # every follower's command link, the same keys
      followers:                    # a follower's own links, instead of the shared ones
        follower1: {posture: {delay: 0.2}, command: {loss: 0.1}}
      prediction: {kind: model, horizon: 0.5}   # model (default) | none: predict the leader
                                    # forward by a posture's age, at most `horizon` s

Followers sharing a link spec draw apart (each its own stream of the link model).
"""

from __future__ import annotations

from collections.abc import Sequence

from fwds_bringup.scenario.schema import Section
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.leader_input import STALE_TIMEOUT
from fwds_kinematics.link import Bursts, CorruptionKind, Jitter, JitterKind, Links, LinkSpec

JITTER_KINDS = tuple(kind.value for kind in JitterKind)
CORRUPTION_KINDS = tuple(kind.value for kind in CorruptionKind)


PREDICTION_KINDS = ("none", "model")
DEFAULT_HORIZON = STALE_TIMEOUT
"""Prediction is on by default, as far as a posture can be old before it is stale: the study
(docs/links.md) finds it better for every controller under delay, loss, bursts and
outages, on circles and on the figure-eight."""
LINK_KINDS = ("posture", "command")
"""The links of a follower: the leader's posture to it, its controller's commands to its
car."""


def parse_links(section: Section, followers: Sequence[str]) -> Links:
    """Each follower's posture and command links (perfect ones where none is given) and the
    prediction."""
    shared = {kind: _link(section.section(kind)) if section.has(kind) else LinkSpec()
              for kind in LINK_KINDS}
    own: dict[str, dict[str, LinkSpec]] = {kind: {} for kind in LINK_KINDS}
    if section.has("followers"):
        by_follower = section.section("followers")
        names = by_follower.keys()
        for name in names:
            if name not in followers:
                raise by_follower.error(
                    name, f"a follower of the scenario ({', '.join(followers)})", name)
            entry = by_follower.section(name)
            for kind in LINK_KINDS:
                if entry.has(kind):
                    own[kind][name] = _link(entry.section(kind))
            entry.close()
        by_follower.close()
    horizon = DEFAULT_HORIZON
    if section.has("prediction"):
        prediction = section.section("prediction")
        kind = prediction.string("kind", "model", choices=PREDICTION_KINDS)
        horizon = (prediction.number("horizon", DEFAULT_HORIZON, positive=True)
                   if kind == "model" else 0.0)
        prediction.close()
    section.close()
    posture, command = ({name: own[kind].get(name, shared[kind]) for name in followers}
                        for kind in LINK_KINDS)
    return Links(posture, horizon, command)


def _probability(section: Section, key: str, default: float | None = 0.0) -> float:
    """A probability; required if ``default`` is None."""
    return section.number(key, default, minimum=0.0, maximum=1.0)


def _link(section: Section) -> LinkSpec:
    jitter = None
    if section.has("jitter"):
        j = section.section("jitter")
        jitter = Jitter(JitterKind(j.string("kind", choices=JITTER_KINDS)),
                        j.number("scale", minimum=0.0), j.number("bound", minimum=0.0))
        j.close()
    bursts = None
    if section.has("bursts"):
        b = section.section("bursts")
        bursts = Bursts(_probability(b, "p", None), _probability(b, "r", None),
                        _probability(b, "loss_good"), _probability(b, "loss_bad", 1.0))
        b.close()
    reorder, reorder_delay = 0.0, 0.0
    if section.has("reorder"):
        r = section.section("reorder")
        reorder, reorder_delay = _probability(r, "probability"), r.number("delay", minimum=0.0)
        r.close()
    corrupt, corruption = 0.0, CorruptionKind.NAN
    if section.has("corrupt"):
        c = section.section("corrupt")
        corrupt = _probability(c, "probability")
        corruption = CorruptionKind(c.string("kind", CorruptionKind.NAN.value,
                                             choices=CORRUPTION_KINDS))
        c.close()
    delay, loss = section.number("delay", 0.0, minimum=0.0), _probability(section, "loss")
    duplicate, outages = _probability(section, "duplicate"), _outages(section)
    seed = section.integer("seed", 0, minimum=0)
    try:
        spec = LinkSpec(delay=delay, jitter=jitter, loss=loss, bursts=bursts,
                        duplicate=duplicate, reorder=reorder, reorder_delay=reorder_delay,
                        corrupt=corrupt, corruption=corruption, outages=outages, seed=seed)
    except ConfigError as error:  # what the link model itself refuses, placed in the file
        raise section.error(error.field, error.allowed, error.found) from None
    section.close()
    return spec


def _outages(section: Section) -> tuple[tuple[float, float], ...]:
    windows = section.sequence("outages", [])
    found = []
    for i, window in enumerate(windows):
        if (not isinstance(window, list) or len(window) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           for v in window)):
            raise section.error(f"outages[{i}]", "[t_start, t_end] in s", window)
        found.append((float(window[0]), float(window[1])))
    return tuple(found)
