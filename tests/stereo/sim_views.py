"""Both views of a scene on the simulated rig, analysed, with the true
camera matrices: what the stereo tests and the benchmark start from."""

from __future__ import annotations

import numpy as np

from fibrobot_core.calibration import project


def simulated_views(scene, *, seed: int, mode: str, zoom: float = 2.0, angle_deg: float = 0.0):
    """(true matrices [P1, P2], analysis results per view, the rotary axis (x, y) in the stage frame)."""
    from fibrobot_core.analysis import analyze_image
    from fibrobot_core.station.bench import open_bench

    bench = open_bench(zoom=zoom, seed=seed, scene=scene)
    try:
        if angle_deg:
            bench.rig.rotary.move_to_deg(angle_deg).wait()
        Ps = [g.P for g in bench.simulation.geometry]
        um_per_px = bench.simulation.um_per_px
        results = [analyze_image(c.grab().image, um_per_px=um_per_px, mode=mode) for c in bench.cameras]
        axis = bench.simulation.field_centre_um[:2]
    finally:
        bench.close()
    return Ps, results, axis


def true_fiber_paths(Ps, results, centerline_um, *, max_gap_px: float = 10.0):
    """The skeleton path of the object that is this true fiber in each view, or None."""
    paths = []
    for P, r in zip(Ps, results):
        uv = project(P, centerline_um)[::10]
        scored = [(np.min(np.linalg.norm(o.path_px[:, None] - uv[None], axis=2), axis=0).mean(), o)
                  for o in r.objects if o.object_class == "fiber" and not o.touches_border]
        if not scored:
            return None
        d, o = min(scored, key=lambda t: t[0])
        if d > max_gap_px:
            return None
        paths.append(o.path_px.astype(float))
    return paths
