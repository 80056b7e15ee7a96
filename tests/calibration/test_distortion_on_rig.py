"""The simulated rig with a distorting lens and the thesis's full dot grid
on the jaws: the calibration measures the distortion and applies it, and
pixels of the frames reach the right 3D points through it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
from fibrobot_core.calibration.store import calibration_document, calibration_from_document
from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
from fibrobot_core.station.bench import open_bench

RIGS = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
LENS_PX = 6.0  # the simulated lens moves the image corners 6 px outwards
SETTINGS = CalibrationSettings(grid=(4, 4, 3), validation=(3, 3, 2), rotary_angles_deg=(-10.0, -5.0, 0.0, 5.0, 10.0))


def _profile(lens_px: float, missing_corner: bool):
    profile = with_ideal_cameras(load_profile(RIGS / "fibrobot2_sim.toml"))
    cameras = tuple(replace(c, simulated=replace(c.simulated, radial_distortion_px=lens_px)) for c in profile.cameras)
    return replace(profile, cameras=cameras, marker=replace(profile.marker, missing_corner=missing_corner))


@pytest.fixture(scope="module")
def calibrated():
    """N calibrated at 3X on a rig whose lenses distort and whose jaws carry the full grid."""
    bench = open_bench(_profile(LENS_PX, missing_corner=False), zoom=3.0, seed=3)
    try:
        bench.simulation.set_marker_noise(0.1, seed=3)
        run = CalibrationRun(bench, "N", SETTINGS, centre_um=bench.simulation.calibration_start("N"))
        cal = run.run()
        yield bench, cal
    finally:
        bench.close()


def test_the_calibration_applies_the_lens_distortion_it_measures(calibrated):
    _bench, cal = calibrated
    assert len(cal.observations) == 48 and all(o.image_px[0] is not None for o in cal.observations)  # full grid
    for cam in cal.cameras:
        assert cam.distortion.applied, cam.distortion.verdict()
        assert cam.distortion.max_shift_px == pytest.approx(LENS_PX, abs=1.5)
        assert cam.solve.error.rms_px < 0.3  # the matrices fit the undistorted points
    assert cal.validation.mean_um < 1.0
    for cam in cal.cameras:  # N points south, down the image (SPEC 1): what oriented the full grid, and seen so
        assert cam.jaw_heading_deg == pytest.approx(90.0, abs=5.0)
    assert not any("jaw_heading_deg" in note for note in cal.notes)
    doc = calibration_document(cal, profile=_bench.profile)
    stored = calibration_from_document(doc)
    for model, cam in zip(stored.distortions, cal.cameras):
        assert model is not None and model.k1 == pytest.approx(cam.distortion.k1)
        assert model.centre_px == pytest.approx(cam.distortion.centre_px)


def _frames(cal, profile, applied: bool) -> RigFrames:
    doc = calibration_document(cal, profile=profile)
    if not applied:  # the same matrices as if the distortion were never applied
        for cam in doc["cameras"]:
            cam["distortion"]["applied"] = False
    stored = calibration_from_document(doc)
    return RigFrames.from_calibrations({"N": stored}, replace(profile, glass_z_um={"N": 0.0}))


def test_pixels_near_the_view_edge_reach_their_3d_points_through_the_distortion(calibrated):
    """Points across the view (as a fiber's would be) projected by the simulator's true lens: triangulated
    and put on a known height through the calibration, with the distortion applied and without."""
    bench, cal = calibrated
    sim = bench.simulation
    h, w = sim.geometry[0].image_shape
    um = sim.um_per_px
    xs = sim.field_centre_um[0] + np.linspace(-0.4, 0.4, 5) * w * um
    ys = sim.field_centre_um[1] + np.linspace(-0.4, 0.4, 5) * h * um
    stage = np.array([(x, y, 50.0) for x in xs for y in ys])
    truth = sim.truth_in_manipulator_frame("N", stage)
    seen = [g.project(stage) for g in sim.geometry]
    errors = {}
    for applied in (True, False):
        frames = _frames(cal, bench.profile, applied)
        f = frames["N"]
        from fibrobot_core.calibration.triangulation import triangulate

        xyz = triangulate(list(f.matrices), [f.ideal(k, seen[k]) for k in range(2)], refine=True)
        on_plane = frames.backproject("N", seen[0], truth[:, 2] - f.glass_z_um)
        errors[applied] = (np.linalg.norm(xyz - truth, axis=1), np.linalg.norm(on_plane[:, :2] - truth[:, :2],
                                                                               axis=1))
        # a point of the frame projected where the frame shows it
        assert np.abs(f.project(0, truth) - seen[0]).max() < (1.0 if applied else 10.0)
    (tri1, plane1), (tri0, plane0) = errors[True], errors[False]
    assert tri1.max() < 3.0 and plane1.max() < 3.0  # the grasp targets' accuracy (SPEC 8: jaws within 40 %)
    assert plane1.max() < 0.5 * plane0.max()  # the lens left in costs the backprojection at the edges
    assert tri1.mean() < tri0.mean()
