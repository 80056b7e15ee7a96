"""The calibration run on the simulated rig, end to end, and its failure modes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from fibrobot_core.calibration.run import (
    CalibrationCancelled,
    CalibrationInterrupted,
    CalibrationRun,
    CalibrationSettings,
)
from fibrobot_core.calibration.store import load_calibration
from fibrobot_core.cli import main
from fibrobot_core.errors import BadInputError, DeviceError
from fibrobot_core.sim.mounts import MARKER_TO_TIP_UM
from fibrobot_core.station.bench import open_bench

RIGS = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
SMALL = CalibrationSettings(grid=(4, 4, 3), validation=(3, 3, 2), rotary_angles_deg=(-10.0, -5.0, 0.0, 5.0, 10.0),
                            distortion_grid=(0, 0))  # no sweep: these tests are of other things


@pytest.mark.slow  # a full calibration, ~15 s
def test_calibrate_command_meets_the_figures_on_the_simulated_rig(tmp_path, capsys):
    """Issue 5's figures: zoom 3X (the default is 2X now, as for every command), marker noise 0.2 px,
    the 144-point cuboid."""
    report_path = tmp_path / "report.json"
    assert main(["calibrate", "--sim", "--manipulator", "N", "--zoom", "3", "--out", str(tmp_path / "store"),
                 "--json", str(report_path)]) == 0
    report = json.loads(report_path.read_text(encoding="utf-8"))
    assert report["schema_version"] == 1 and report["zoom"] == pytest.approx(3.0)
    (n,) = report["manipulators"]
    assert n["name"] == "N" and len(n["cameras"]) == 2
    assert all(c["rms_px"] <= 0.35 for c in n["cameras"])
    for c in n["cameras"]:  # the simulated lenses do not distort: measured, said, not applied
        assert c["distortion"]["applied"] is False and "not applied" in c["distortion"]["verdict"]
    assert n["validation"]["points"] == 144
    assert n["validation"]["mean_um"] <= 1.0 and n["validation"]["max_um"] <= 3.0
    assert np.allclose(n["marker_to_tip_um"], MARKER_TO_TIP_UM, atol=6.0)
    # the rotary axis: through the stage's centre of rotation, vertical
    bench = open_bench(zoom=3.0)
    truth = bench.simulation.truth_in_manipulator_frame("N", [2000.0, 1700.0, 0.0])
    bench.close()
    axis = n["rotary_axis"]
    assert np.hypot(axis["centre_um"][0] - truth[0], axis["centre_um"][1] - truth[1]) < 5.0
    assert axis["direction"][2] > np.cos(np.radians(1.0))
    stored = load_calibration(n["saved_to"])
    assert stored.manipulator == "N" and len(stored.matrices) == 2 and stored.zoom == pytest.approx(3.0)
    assert len(stored.document["points"]) == 100 and len(stored.document["validation"]["errors_um"]) == 144
    out = capsys.readouterr().out
    assert "validation (triangulation, 144 points)" in out
    assert "camera 1: radial distortion moves points by up to" in out and "not applied" in out


@pytest.fixture
def bench():
    b = open_bench(zoom=3.0, seed=4)
    yield b
    b.close()


def test_robust_solve_survives_wrong_marker_positions(bench):
    bench.simulation.set_marker_noise(0.2, 0.15, seed=4)
    run = CalibrationRun(bench, "W", SMALL, centre_um=bench.simulation.calibration_start("W"))
    run.collect()
    cams = run.solve()
    assert all(c.solve.rejected for c in cams)  # some were caught ...
    assert all(c.solve.error.rms_px < 0.4 for c in cams)  # ... and the rest fit
    run.collect_validation(cams)
    v = run.validate(cams)
    assert v.points == 18 and v.mean_um < 1.5


def test_cancel_keeps_the_points(bench):
    run = CalibrationRun(bench, "N", SMALL, centre_um=bench.simulation.calibration_start("N"))
    run.progress = lambda phase, done, total: run.cancel.set() if done == 10 else None
    with pytest.raises(CalibrationCancelled, match="after 10 calibration points"):
        run.collect()
    assert len(run.observations) == 10


def test_camera_failing_mid_run_keeps_the_points_and_the_run_resumes(bench):
    cam = bench.cameras[1]
    real_grab, calls = cam._do_grab, {"n": 0}

    def failing(timeout_s):
        calls["n"] += 1
        if calls["n"] == 20:
            raise DeviceError("camera 2: GigE link lost")
        return real_grab(timeout_s)

    cam._do_grab = failing
    run = CalibrationRun(bench, "N", SMALL, centre_um=bench.simulation.calibration_start("N"))
    with pytest.raises(CalibrationInterrupted, match="19 calibration and 0 validation points are kept"):
        run.collect()
    assert len(run.observations) == 19
    partial = run.solve_partial()  # solve with what there is
    assert partial.partial and all(c.solve.error.rms_px < 0.4 for c in partial.cameras)
    run.resume()  # the camera is back
    assert len(run.observations) == 48


def test_marker_lost_in_one_camera_is_named(bench, monkeypatch):
    import fibrobot_core.calibration.run as run_module

    real = run_module.track_marker
    seen = {"n": 0}

    def lose_every_second(image, pattern, **kw):
        seen["n"] += 1
        return None if seen["n"] % 2 == 0 else real(image, pattern, **kw)  # camera 2 never sees it

    monkeypatch.setattr(run_module, "track_marker", lose_every_second)
    run = CalibrationRun(bench, "N", SMALL, centre_um=bench.simulation.calibration_start("N"))
    run.collect()
    with pytest.raises(BadInputError, match="camera 2 saw the marker at 0 of 48 calibration points"):
        run.solve()


def test_fibrobot1_single_camera_validates_on_the_known_height(tmp_path):
    b = open_bench(RIGS / "fibrobot1_sim.toml", zoom=2.0, seed=2)
    try:
        run = CalibrationRun(b, "S", SMALL, centre_um=b.simulation.calibration_start("S"))
        run.collect()
        cams = run.solve()
        assert len(cams) == 1 and cams[0].solve.error.rms_px < 0.35
        run.collect_validation(cams)
        v = run.validate(cams)
        assert v.method == "plane" and v.mean_um < 1.5
        assert run.measure_tip(cams) is None  # needs two views
    finally:
        b.close()


def test_calibrate_needs_the_sim_flag_with_a_simulated_profile(capsys):
    assert main(["calibrate", "--manipulator", "N"]) == 2
    assert "is simulated: add --sim" in capsys.readouterr().err


def test_a_jaw_seen_pointing_against_the_profile_is_noted(tmp_path):
    """The missing-corner grid needs no direction, and tells where the jaw points: a profile that says
    otherwise (which would misorient a full grid) is named with what the views show."""
    from dataclasses import replace

    from fibrobot_core.hardware.profile import load_profile

    profile = load_profile(None)
    wrong = replace(profile, jaw_heading_deg={**profile.jaw_heading_deg, "S": 90.0})  # S points north, -90
    b = open_bench(wrong, zoom=3.0, seed=4)
    try:
        small = replace(SMALL, grid=(3, 3, 3))
        run = CalibrationRun(b, "S", small, centre_um=b.simulation.calibration_start("S"))
        run.collect()
        cams = run.solve()
        assert all(c.jaw_heading_deg == pytest.approx(-90.0, abs=5.0) for c in cams)
        (first, second) = run.heading_problems(cams)
        assert re.search(r"camera 1 saw S's jaw pointing -(8[5-9]|9[0-5]) degrees", first)
        assert "says 90: set it to what the views show" in first
        assert run.heading_problems(cams, tolerance_deg=181.0) == []
    finally:
        b.close()
