"""Grasp targets through a distorting lens: Fibrobot I's wet fibers, found
in the frame and put on the glass through the calibration's matrix, land
where the fibers lie when the frame's distortion is undistorted first."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.automation.targets import detect, project_to_view
from fibrobot_core.calibration.distortion import RadialModel
from fibrobot_core.calibration.store import calibration_from_document
from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
from fibrobot_core.station.bench import open_bench

RIGS = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
LENS_PX = 8.0


def _lens(geometry) -> RadialModel:
    h, w = geometry.image_shape
    c = (float(geometry.K[0, 2]), float(geometry.K[1, 2]))
    corner = max(np.hypot(u - c[0], v - c[1]) for u in (0.0, w - 1.0) for v in (0.0, h - 1.0))
    return RadialModel(geometry.distortion_px / corner ** 3, 0.0, c)


def _frames(geometry, profile, applied: bool) -> RigFrames:
    """N's frame taken to be the stage's, with the true matrix (and the true lens, when ``applied``)."""
    distortion = {**_lens(geometry).to_dict(), "max_shift_px": LENS_PX, "significant": True, "applied": applied}
    doc = {"format": "fibrobot.calibration", "version": 1, "created": "2026-12-17T10:00:00+00:00",
           "manipulator": "N", "rig": {"name": profile.name, "profile": "x"}, "zoom": 2.0, "partial": False,
           "cameras": [{"name": profile.cameras[0].name, "P": geometry.P.tolist(), "distortion": distortion}]}
    return RigFrames.from_calibrations({"N": calibration_from_document(doc)}, replace(profile, glass_z_um={"N": 0.0}))


def test_wet_grasp_targets_land_on_the_fibers_through_the_lens():
    profile = with_ideal_cameras(load_profile(RIGS / "fibrobot1_sim.toml"))
    profile = replace(profile, cameras=tuple(replace(c, simulated=replace(c.simulated, radial_distortion_px=LENS_PX))
                                             for c in profile.cameras))
    bench = open_bench(profile, zoom=2.0, seed=1)
    try:
        geometry = bench.simulation.geometry[0]
        image = bench.cameras[0].grab().image
        fibers = bench.simulation.scene.fibers
    finally:
        bench.close()
    truth = cKDTree(np.vstack([f.centerline_um[:, :2] for f in fibers]))
    errors = {}
    for applied in (True, False):
        frames = _frames(geometry, profile, applied)
        found = detect([image], frames, "wet")
        assert len(found.candidates) >= 3
        errors[applied] = np.array([np.median(truth.query(c.centerline_um[:, :2])[0]) for c in found.candidates])
        # a target's point drawn back on the frame lands on the fiber's path there
        c = found.candidates[0]
        uv = project_to_view(frames, "N", c.centerline_um)
        path = np.asarray(c.paths_px[0])
        gap = np.median(cKDTree(path).query(uv)[0])
        assert gap < (1.0 if applied else 10.0)
    assert errors[True].max() < 2.0  # about the rendering's own 1.3 µm off the drawn centerline
    assert errors[True].max() < errors[False].max() and errors[True].mean() < errors[False].mean()


@pytest.mark.slow  # three calibrations with their distortion sweeps and a cycle, ~30 s
def test_a_dry_fiber_cycle_succeeds_on_a_rig_whose_lenses_distort_and_jaws_carry_full_grids():
    """Calibrated on the simulated rig as an operator would (its lenses 6 px at the corners, the thesis's
    full dot grids on the jaws), the distortion is measured and applied, and a cycle grasps its fiber:
    the simulator's grasp judge says so from the true geometry."""
    from fibrobot_core.calibration.run import CalibrationSettings
    from fibrobot_core.station.station import Station

    profile = load_profile(RIGS / "fibrobot2_sim.toml")
    profile = replace(profile, marker=replace(profile.marker, missing_corner=False),
                      cameras=tuple(replace(c, simulated=replace(c.simulated, radial_distortion_px=6.0))
                                    for c in profile.cameras))
    station = Station("dry-fiber", profile=profile,
                      calibration_settings=CalibrationSettings(grid=(3, 3, 3), validation=(3, 3, 2)))
    try:
        for cal in station.calibrations.values():
            for cam in cal.document["cameras"]:
                assert cam["distortion"]["applied"] and cam["distortion"]["max_shift_px"] == pytest.approx(6.0,
                                                                                                          abs=1.5)
            assert cal.document["validation"]["mean_um"] < 1.0
        result = station.cycle()
        assert result.outcome == "success", (result.cause, result.judge)
    finally:
        station.close()
