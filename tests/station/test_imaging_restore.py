"""A cancelled calibration puts the optics and lights back as they were before it (issue 18: the
backlight was left at 0 %, the views black and Detect found "0 objects")."""

from __future__ import annotations

import threading

import pytest

from fibrobot_core.calibration.run import CalibrationCancelled
from fibrobot_core.station.calibrating import calibrate, check_marker, imaging_before, restore_imaging
from fibrobot_core.station.station import Station
from tests.conftest import FAST_CALIBRATION


@pytest.fixture
def station(stereo_calibration):
    st = Station("dry-fiber", calibration=stereo_calibration)
    yield st
    st.close()


def _cancelled_run(station, after_points: int) -> None:
    cancel = threading.Event()

    def progress(phase, k, n):
        if k >= after_points:
            cancel.set()
    check_marker(station, "S", FAST_CALIBRATION)
    with pytest.raises(CalibrationCancelled):
        calibrate(station, "S", FAST_CALIBRATION, cancel=cancel, progress=progress)


def test_a_cancelled_calibration_gets_the_lights_exposure_gain_and_zoom_back(station):
    station.set_imaging({"backlight_percent": 70.0, "exposure_us": 15000.0, "gain_db": 2.0})
    before = imaging_before(station)
    station.set_imaging({"zoom": 2.5})  # the wizard's first page went to another zoom
    _cancelled_run(station, 3)
    rig = station.rig
    assert not rig.calibration_light.on  # the run itself puts its lights back, however it ends
    said = restore_imaging(station, before)
    assert rig.backlight.intensity_percent == 70.0 and not rig.calibration_light.on
    cam = station.bench.cameras[0]
    assert cam.exposure_us == 15000.0 and cam.gain_db == 2.0
    assert rig.optics.zoom() == pytest.approx(2.0, rel=1e-3) and any("zoom" in s for s in said)


def test_after_a_stop_the_lights_come_back_but_nothing_moves(station):
    before = imaging_before(station)
    station.set_imaging({"zoom": 2.5})
    _cancelled_run(station, 2)
    station.stop_all("test stop")
    positions = station.positions()
    said = restore_imaging(station, before)
    assert station.rig.backlight.intensity_percent == before["backlight_percent"]
    assert not station.rig.calibration_light.on
    assert station.rig.optics.zoom() == pytest.approx(2.5, rel=1e-3)  # the zoom is motion: not while stopped
    assert any("zoom" in s and "Resume" in s for s in said)
    assert station.positions() == positions
