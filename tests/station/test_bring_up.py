"""Bring-up on the simulated rig (issue 16): powered up unreferenced, it is brought to a successful cycle
by the operator's own actions, in the order a rig engineer takes them on the real rig -- nothing is done
for them (``bring_up``: no referencing at opening, no calibration on first use)."""

from __future__ import annotations

import pytest

from fibrobot_core.calibration.run import CalibrationSettings
from fibrobot_core.errors import NotReferenced
from fibrobot_core.sim.rig import SAMPLE_HEIGHT_UM
from fibrobot_core.station import calibrating
from fibrobot_core.station.station import Station

QUICK = CalibrationSettings(grid=(4, 4, 3), validation=(4, 4, 2))


@pytest.fixture
def powered_up(tmp_path):
    from fibrobot_core.station.data_dir import DataDir
    station = Station("dry-fiber", bring_up=True, data=DataDir(tmp_path / "data"), calibration_settings=QUICK)
    yield station
    station.close()


def test_from_an_unreferenced_power_up_to_a_successful_cycle(powered_up):
    station = powered_up
    said = []
    station.events.status.connect(said.append)
    # 1. as powered up: every axis unknown, nothing moves, the cycle refused naming what to do
    assert set(station.unreferenced) == set(station.rig.axes)
    assert "Reference first" in station.refuse_cycle()
    with pytest.raises(NotReferenced, match="reference"):
        calibrating.calibrate(station, "N")
    # 2. Rig > Reference
    done = station.reference()
    assert all(a.referenced for a in done) and station.unreferenced == ()
    assert any("keep-out zones cannot be checked" in line for line in said)
    assert "not calibrated" in station.refuse_cycle()
    # 3. Rig > Calibrate N, then S (the wizard's procedure)
    for name in ("N", "S"):
        cal = calibrating.calibrate(station, name)
        path = calibrating.save_calibration(station, cal)
        calibrating.after_calibration(station)
        station.use_calibration(path)
    assert station.refuse_cycle() is None
    # 4. Rig > Autofocus at the zoom in use: the sample plane within a quarter of the depth of field
    sim = station.bench.simulation
    focus = station.autofocus()
    found = next(iter(focus.values()))
    truth = sim.focus.steps_for_plane(SAMPLE_HEIGHT_UM)
    dof_steps = sim.focus.depth_of_field_um(station.zoom) / sim.focus.um_per_step
    assert abs(found.in_focus_steps - truth) <= dof_steps / 4, (found.in_focus_steps, truth, dof_steps)
    # 5. Rig > Touch down: the glass under each jaw within 5 µm of the simulator's truth
    touched = station.touch_down()
    assert set(touched) >= {"N", "S"}
    assert not station.frames.guessed
    for name, td in touched.items():
        assert abs(td.contact_z_um - sim.glass.contact_z_um(name)) <= 5.0, name
    # 6. Auto-grasp
    results = [station.cycle() for _ in range(3)]
    assert any(r.outcome == "success" for r in results), [r.outcome for r in results]
