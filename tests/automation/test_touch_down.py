"""Touch-down on the simulated rig, whose glass stops a tip lowered onto it (the simulator's own mount
geometry): the glass found within 5 µm of the truth by each jaw, refused when no glass is within the
maximum travel or without a calibration or a reference, stopped by the stop, and the cycles' heights
taken from it."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.automation.heights import HeightsStore
from fibrobot_core.automation.touch_down import TouchDownFailed, refuse_touch_down, touch_down
from fibrobot_core.errors import BadInputError


def test_each_jaw_finds_the_glass_within_5_um_of_the_truth(bond_rig):
    from fibrobot_core.automation.frames import RigFrames

    sim = bond_rig.bench.simulation
    guessed = RigFrames.from_calibrations(bond_rig.calibrations, bond_rig.profile)  # without a touch-down
    assert guessed.guessed == ["N", "S", "W"] and guessed["N"].glass_source == "debris particle"
    assert bond_rig.frames.guessed == []  # the simulated rig touched down on first use
    found = bond_rig.touch_down()
    assert sorted(found) == ["N", "S", "W"]
    guess_errors = []
    for name, td in found.items():
        truth = sim.glass.contact_z_um(name)
        assert abs(td.contact_z_um - truth) < 5.0, name
        f = bond_rig.frames[name]  # the frames, hence the cycles, on the measured glass
        assert f.glass_source.startswith("touch-down")
        assert f.glass_z_um == pytest.approx(td.contact_z_um + f.marker_to_tip_um[2])
        guess_errors.append(abs(guessed[name].glass_z_um - f.glass_z_um))
        z = bond_rig.rig.manipulators[name].position_um()[2]
        assert z > truth + 500  # back up, at its ready position
    assert max(guess_errors) > 1.0  # the debris guess was off where the touch-down was not
    kept = HeightsStore(bond_rig.store.folder).load()
    assert {n: t.contact_um for n, t in kept.items()} == {n: t.contact_um for n, t in found.items()}
    assert all(t.measured_at.endswith("Z") for t in kept.values())


def test_a_station_without_measured_heights_warns_and_the_simulated_rig_measures_them(stereo_calibration):
    from fibrobot_core.station.station import Station

    said = []
    station = Station("dry-fiber", calibration=stereo_calibration, progress=said.append)
    try:
        assert any("not measured" in s and "fibrobot touch-down" in s for s in said)
        assert any(s.startswith("touch-down N: glass met") for s in said)
        assert station.frames.guessed == []
    finally:
        station.close()


def test_no_glass_within_the_maximum_travel_is_refused_and_the_tip_raised(dry_rig):
    sim = dry_rig.bench.simulation
    kept_before = HeightsStore(dry_rig.store.folder).load()  # (measured when the simulated rig opened)
    sim.glass.z_um = -200.0  # the slide 200 µm lower than expected: beyond the 40 µm allowed below
    with pytest.raises(TouchDownFailed, match="no glass within 40 µm below"):
        dry_rig.touch_down(["N"])
    lowest_allowed = dry_rig.frames["N"].glass_z_um - dry_rig.frames["N"].marker_to_tip_um[2] - 40.0
    z = dry_rig.rig.manipulators["N"].position_um()[2]
    assert z > lowest_allowed + 50  # raised again
    assert HeightsStore(dry_rig.store.folder).load() == kept_before  # nothing new kept
    sim.glass.z_um = None  # no slide at all
    dry_rig.recover()
    with pytest.raises(TouchDownFailed):
        dry_rig.touch_down(["S"])


def test_refused_without_a_calibration_or_a_reference(dry_rig):
    rig = dry_rig.rig
    assert "calibrate" in refuse_touch_down(rig, None, ["N"])
    unit = dry_rig.bench.simulation.devices.units["mcs0"]
    unit.power_cycle()  # the positions unknown
    sent = len(unit.received)
    with pytest.raises(BadInputError, match="not referenced: reference the axes first"):
        dry_rig.touch_down(["N"])
    moves = [line for line in list(unit.received)[sent:] if line.startswith((b":MPA", b":MPR"))]
    assert not moves  # refused before anything moved


def test_a_stop_during_the_lowering_stops_the_axis(dry_rig):
    rig, frames = dry_rig.rig, dry_rig.frames
    sim = dry_rig.bench.simulation
    polls = {"n": 0}

    class Stop(Exception):
        pass

    def check():
        polls["n"] += 1
        if polls["n"] == 200:  # (well into the slow lowering)
            raise Stop("STOP ALL")

    with pytest.raises(Stop):
        touch_down(rig, frames, "N", dry_rig.image_shape, check=check)
    z = rig.manipulators["N"].position_um()[2]
    sim.clock.sleep(2.0)
    assert rig.manipulators["N"].position_um()[2] == z  # stopped, not driving on
    assert z > sim.glass.contact_z_um("N")


def test_the_cycle_lands_on_the_measured_glass(dry_rig):
    sim = dry_rig.bench.simulation
    dry_rig.touch_down()
    lowest = {}
    units = sim.devices.units
    blocked = []

    def watch(line):
        for ch in units["mcs0"].channels:
            if ch.blocked:
                blocked.append(line)

    units["mcs0"].on_command.append(watch)
    result = dry_rig.cycle()
    assert result.outcome in ("success", "failure", "nothing"), result.cause
    assert not blocked  # no jaw pushed into the glass
    for name, tip in (result.grasp_points_um or {}).items():
        f = dry_rig.frames[name]
        lowest[name] = np.asarray(tip)[2] - f.glass_z_um
        assert 5.0 - 0.01 <= lowest[name] <= 20.0 + 0.01  # the band above the measured glass (tips recorded to 0.01 µm)
