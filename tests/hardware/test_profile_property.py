"""A property of the profile loader (issue 19, deliver 8): for every profile it
accepts, every keep-out zone holds a point that the motion checks refuse as a
target, and every soft limit refuses a target beyond it.

The profiles are generated around the built-in Fibrobot II's, with numbers
that are sometimes out of order, non-finite, huge or of the wrong type, and
manipulator names that are sometimes wrong; the checks are the ones the
motion code runs (``Manipulator.check``: the axes' soft limits, then the
keep-out zones; ``SoftLimits.check``), on the rig the profile builds.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import LimitError, ProfileError
from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.profile import profile_from_mapping
from fibrobot_core.hardware.rig import Rig

SPECIAL = [math.nan, math.inf, -math.inf, 1e12, -1e12, 0.0, 2_147_483.0, 2_147_484.0, "1", True, None, [1.0],
           {"a": 1}]


def noisy(draw, noise: int) -> bool:
    """Whether this value is spoilt: ``noise`` in 100 of them are."""
    return draw(st.integers(0, 99)) < noise


def number(draw, noise: int):
    """A coordinate or limit: mostly a plain number, sometimes non-finite, huge or of the wrong type."""
    if noisy(draw, noise):
        return draw(st.sampled_from(SPECIAL))
    return draw(st.one_of(st.floats(-30_000, 30_000, allow_nan=False), st.integers(-30_000, 30_000)))


def ordered(draw, noise: int, low, high):
    """(low, high) put in order, unless the noise leaves them as drawn."""
    plain = all(isinstance(v, (int, float)) and not isinstance(v, bool) and v == v for v in (low, high))
    return (low, high) if noisy(draw, noise) or not plain else tuple(sorted((low, high)))


@st.composite
def profiles(draw):
    noise = draw(st.sampled_from([0, 0, 1, 3, 10, 30]))  # how spoilt this profile is
    axes = {}
    manipulators = draw(st.lists(st.sampled_from("NSW"), unique=True, max_size=3))
    channel = 0

    def limits():
        pair = list(ordered(draw, noise, number(draw, noise), number(draw, noise)))
        return pair[:1] if noisy(draw, noise) else pair

    for m in manipulators:
        for a in "xyz":
            axis = {"controller": "mcs0", "channel": channel, "limits": limits()}
            if draw(st.integers(0, 5)) == 0:
                axis["speed"] = (draw(st.sampled_from(SPECIAL)) if noisy(draw, noise)
                                 else draw(st.floats(1e-5, 2e5)))
            axes[f"{m}.{a}"] = axis
            channel += 1
    if draw(st.booleans()):
        axes["stage.x"] = {"controller": "mcs1", "channel": 3, "limits": limits()}
    if draw(st.booleans()):
        axes["rotary"] = {"controller": "mcs1", "channel": 5, "kind": "rotary", "limits": limits()}
    zones = []
    for _ in range(draw(st.integers(0, 4))):
        names = ["N", "n", "X", "stage"] if noisy(draw, noise) or not manipulators else manipulators
        corners = [ordered(draw, noise, number(draw, noise), number(draw, noise)) for _ in range(3)]
        zones.append({"manipulator": draw(st.sampled_from(names)), "low": [c[0] for c in corners],
                      "high": [c[1] for c in corners]})
    return {"name": "generated", "controllers": [{"name": "mcs0", "url": "sim", "sim_unit": 0},
                                                  {"name": "mcs1", "url": "sim", "sim_unit": 1}],
            "axes": axes, "keep_out": zones}


def offline_rig(profile) -> Rig:
    """The rig a profile builds, with controllers that are never talked to (the checks send nothing)."""
    return Rig(profile, {c.name: McsController(transport=None) for c in profile.controllers}, VirtualClock())


def beyond(value: float, sign: float) -> float:
    return value + sign * max(1.0, abs(value) * 1e-9)


def check_accepted(profile) -> None:
    rig = offline_rig(profile)
    for zone in profile.keep_out:
        manipulator = rig.manipulators[zone.manipulator]  # a zone names a manipulator the rig has
        centre = tuple((lo + hi) / 2 for lo, hi in zip(zone.low, zone.high))
        assert zone.contains(centre)
        with pytest.raises(LimitError):
            manipulator.check(centre)
        # where the zone overlaps the axes' travel, it is the zone that refuses
        axes = (manipulator.x, manipulator.y, manipulator.z)
        lows = [max(lo, a.limits.low) for lo, a in zip(zone.low, axes)]
        highs = [min(hi, a.limits.high) for hi, a in zip(zone.high, axes)]
        if all(lo <= hi for lo, hi in zip(lows, highs)):
            with pytest.raises(LimitError, match="keep-out zone"):
                manipulator.check(tuple((lo + hi) / 2 for lo, hi in zip(lows, highs)))
    for axis in rig.axes.values():
        low, high = axis.limits.low, axis.limits.high
        assert math.isfinite(low) and math.isfinite(high) and low < high
        for target in (beyond(low, -1), beyond(high, +1), math.nan, math.inf):
            with pytest.raises(LimitError, match=axis.name):
                axis.limits.check(axis.name, target, axis.unit)
        axis.limits.check(axis.name, (low + high) / 2, axis.unit)  # inside: accepted


def test_every_accepted_profile_protects_its_keep_out_zones_and_limits():
    seen = {"accepted": 0, "refused": 0, "zones": 0}

    @settings(max_examples=400, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(profiles())
    def check(data):
        try:
            profile = profile_from_mapping(data, "generated.toml")
        except ProfileError as exc:
            seen["refused"] += 1
            assert all(line.startswith("generated.toml: ") for line in str(exc).splitlines())
            return
        seen["accepted"] += 1
        seen["zones"] += len(profile.keep_out)
        check_accepted(profile)

    check()
    # the generator makes both kinds often enough for the property to mean something
    assert seen["accepted"] >= 40 and seen["refused"] >= 40 and seen["zones"] >= 40, seen
