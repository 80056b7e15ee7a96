"""The rotary axis is found on a real camera's frames: the debris particle it follows stands out of an
uneven, vignetted background with hot pixels (issue 15's realistic simulated cameras)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.sim.sample_mix import make_scene
from fibrobot_core.station.bench import open_bench


@pytest.mark.parametrize("manipulator, seed", [("N", 0), ("S", 0), ("S", 1)])
def test_the_rotary_axis_is_followed_on_the_realistic_cameras(manipulator, seed):
    profile = load_profile()
    assert not profile.cameras[0].simulated.ideal  # the built-in rig's realistic cameras
    bench = open_bench(profile, zoom=2.0, seed=0, scene=make_scene("dry-fiber", seed))  # as the station opens it
    try:
        sim = bench.simulation
        run = CalibrationRun(bench, manipulator, CalibrationSettings())
        # the cameras' true matrices (stage frame) stand in for a calibration's
        cameras = [SimpleNamespace(P=g.P) for g in sim.geometry]
        axis, why = run.calibrate_rotary(cameras)
        assert why is None, why
        assert np.hypot(axis.centre_um[0] - sim.field_centre_um[0], axis.centre_um[1] - sim.field_centre_um[1]) < 10
        assert abs(axis.direction[2]) > np.cos(np.radians(1.5))
    finally:
        bench.close()
