"""The stereo analysis of views through a distorting lens: with each view's
distortion the fibers' pixels are undistorted before they meet the
matrices, and the 3D fibers come out where they are."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.calibration.distortion import RadialModel
from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
from fibrobot_core.sim.dry_scene import random_dry_scene
from fibrobot_core.station.bench import open_bench
from fibrobot_core.stereo.compare import compare_curves

RIGS = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
LENS_PX = 8.0


def _lens_model(geometry) -> RadialModel:
    """The simulator's lens as the distortion model (what a calibration applying it finds)."""
    h, w = geometry.image_shape
    c = (float(geometry.K[0, 2]), float(geometry.K[1, 2]))
    corner = max(np.hypot(u - c[0], v - c[1]) for u in (0.0, w - 1.0) for v in (0.0, h - 1.0))
    return RadialModel(geometry.distortion_px / corner ** 3, 0.0, c)


def test_fibers_seen_through_a_distorting_lens_are_reconstructed_where_they_are():
    profile = with_ideal_cameras(load_profile(RIGS / "fibrobot2_sim.toml"))
    profile = replace(profile, cameras=tuple(replace(c, simulated=replace(c.simulated, radial_distortion_px=LENS_PX))
                                             for c in profile.cameras))
    scene = random_dry_scene(3, n_bonds=0, n_fibers=8, n_debris=0)
    bench = open_bench(profile, zoom=2.0, seed=3, scene=scene)
    try:
        geometry = bench.simulation.geometry
        images = [c.grab().image for c in bench.cameras]
    finally:
        bench.close()
    Ps = [g.P for g in geometry]
    models = [_lens_model(g) for g in geometry]
    errors = {}
    for applied in (True, False):
        res = analyze_pair(images, Ps, mode="dry-fiber", distortions=models if applied else None)
        found = []
        for e in res["objects"]:
            if e.get("centerline_um") is None or "epipolar" in (e.get("reason") or ""):
                continue  # not reconstructed, or flagged for the stage to turn it
            c = np.asarray(e["centerline_um"])
            best = min((compare_curves(c, f.centerline_um) for f in scene.fibers), key=lambda r: r.mean_um)
            found.append(best.mean_um)
            if applied:  # the correspondences are the frames' own pixels, on the fiber's path in view 1
                corr = np.asarray(e["correspondences"])[:, 0]
                path = np.asarray(e["path_px"])
                assert np.median(np.min(np.linalg.norm(corr[:, None] - path[None], axis=2), axis=1)) < 1.5
        errors[applied] = np.array(found)
    assert len(errors[True]) >= 4
    assert np.median(errors[True]) < 3.0
    assert np.median(errors[True]) < np.median(errors[False])
