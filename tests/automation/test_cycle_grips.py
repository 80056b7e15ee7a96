"""The cycle's close on the simulated rig: the closed-loop jaws stop where the fiber blocks them and
hold there (the opening about the fiber's true width), an empty close ends the cycle as "nothing in
the jaws" rather than a timeout fault, and Fibrobot I's voltage grippers close through MGOA."""

from __future__ import annotations

from dataclasses import replace

import pytest


def test_the_jaws_hold_the_fiber_where_it_blocks_them(dry_rig):
    auto = dry_rig
    auto.new_sample(301)
    sim = auto.bench.simulation
    result = auto.cycle(301)
    assert result.outcome == "success", result.cause
    assert [g["stopped"] for g in result.grips] == ["blocked", "blocked"] and all(g["held"] for g in result.grips)
    grasps = sim.handling.log.grasps[-2:]
    width = sim.scene.fibers[grasps[0][1].fiber].width_um  # the truth, off the wire
    for grip, (_g, verdict) in zip(result.grips, grasps):
        assert verdict.holds and verdict.measured["squeeze_um"] > 0
        assert width * 0.9 < grip["opening_um"] < width * 1.25, (grip, width)  # the width across the jaws
    assert result.to_dict()["grips"] == result.grips


def test_an_empty_close_is_nothing_in_the_jaws_not_a_fault(dry_rig):
    auto = dry_rig
    # the jaws close above the fiber
    auto.params = replace(auto.params, jaw_bottom_min_um=450.0, jaw_bottom_max_um=450.0)
    auto.new_sample(301)
    result = auto.cycle(301)
    assert result.outcome == "failure" and result.cause.startswith("nothing in the jaws: N: nothing met down to"), \
        result.cause
    width = result.grips[0]["expected_width_um"]  # the fiber's measured width: the jaws closed to it less 10 µm
    assert [(g["held"], g["stopped"]) for g in result.grips] == [(False, "width")] * 2
    assert result.grips[0]["opening_um"] == pytest.approx(width - 10.0, abs=0.05)
    steps = [s for s, _t in result.steps]
    assert steps[steps.index("close") + 1:] == ["release"]  # nothing lifted, the grippers went back
    assert result.safe_state is None


def test_fibrobot1s_voltage_grippers_close_through_mgoa_and_hold_the_fiber(wet_rig):
    auto = wet_rig
    auto.new_sample(301)
    sim = auto.bench.simulation
    unit = sim.devices.units["mcs1"]
    sent = len(unit.received)
    result = auto.cycle(301)
    assert result.outcome == "success", result.cause
    assert [(g["stopped"], g["held"]) for g in result.grips] == [("open-loop", None)] * 2
    commands = [c for c in unit.received[sent:] if c.startswith((b":MGOA0,", b":MGOA1,"))]
    assert commands and not any(c.startswith((b":MPA0,", b":MPA1,")) for c in unit.received[sent:])
    for _g, verdict in sim.handling.log.grasps[-2:]:
        assert verdict.holds and verdict.measured["squeeze_um"] > 0  # the jaws sit on the fiber
    opened = [unit.read_channel(k) / 1000 for k in (0, 1)]
    # opened again, as far as the calibration knows the jaws (their own curve is a few µm off it)
    assert opened == pytest.approx([auto.params.opening_um] * 2, abs=10.0), opened
