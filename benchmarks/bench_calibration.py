"""Calibration figures (issue 5): the Model House data, the speed of the
DLT and of marker detection, and full calibrations on the simulated rig.

    python benchmarks/bench_calibration.py [--quick]

``--quick`` skips the 1X and 7X calibrations and the outlier run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.calibration import dlt, project, reprojection_error, triangulate  # noqa: E402
from fibrobot_core.calibration.marker_tracker import track_marker  # noqa: E402
from fibrobot_core.calibration.run import CalibrationRun  # noqa: E402
from fibrobot_core.station.bench import open_bench  # noqa: E402
from tests.calibration.house import load_house, view_correspondences  # noqa: E402

SHARED = ROOT.parent / "shared" / "data"


def house_figures() -> None:
    points, matrices, corners, nview = load_house(SHARED)
    worst_gap = -np.inf
    rows = []
    for v in range(10):
        uv, X, _ = view_correspondences(points, corners, nview, v)
        ours = reprojection_error(dlt(uv, X), uv, X).rms_px
        published = reprojection_error(matrices[v], uv, X).rms_px
        worst_gap = max(worst_gap, ours - published)
        rows.append(f"{v}: {ours:.3f}/{published:.3f}")
    print("Model House, DLT vs published reprojection RMS px per view: " + ", ".join(rows))
    print(f"  largest excess of ours over the published: {worst_gap:+.4f} px (target <= +0.05)")
    both = (nview[:, 0] >= 0) & (nview[:, 1] >= 0)
    uv0, uv1 = corners[0][nview[both, 0]], corners[1][nview[both, 1]]
    for refine in (False, True):
        X = triangulate([matrices[0], matrices[1]], [uv0, uv1], refine=refine)
        err = np.linalg.norm(X - points[both], axis=1)
        print(f"  views 0+1 triangulation ({'refined' if refine else 'linear'}), {both.sum()} points: median "
              f"{np.median(err):.4f}, mean {err.mean():.4f} scene units (target median <= 0.02)")


def dlt_speed(repeats: int = 300) -> None:
    rng = np.random.default_rng(0)
    P = np.array([[0.167, 0.016, 0.042, 1177.7], [0.016, 0.172, 0.001, 951.5], [1e-7, 2e-7, 1e-7, 1.0]])
    X = rng.uniform(-3000, 3000, (200, 3))
    uv = project(P, X) + rng.normal(0, 0.2, (200, 2))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        dlt(uv, X)
        times.append(time.perf_counter() - t)
    print(f"DLT on 200 points: median {statistics.median(times) * 1e3:.3f} ms (target <= 1 ms)")


def marker_speed() -> None:
    bench = open_bench(zoom=3.0, seed=0)
    sim = bench.simulation
    centre = sim.calibration_start("N")
    rig = bench.rig
    for name in ("S", "W"):
        for st in rig.manipulators[name].move_to_um((0.0, -9000.0, 1000.0)):
            st.wait()
    rig.backlight.set_intensity_percent(0)
    rig.calibration_light.set_intensity_percent(100)
    times = []
    for offset in np.linspace(-400, 400, 6):
        for st in rig.manipulators["N"].move_to_um((centre[0] + offset, centre[1] - offset / 2, centre[2])):
            st.wait()
        for cam in bench.cameras:
            image = cam.grab().image
            track_marker(image)  # warm
            t = time.perf_counter()
            found = track_marker(image)
            times.append(time.perf_counter() - t)
            assert found is not None
    bench.close()
    print(f"marker detection, full 2452 x 2056 frame at 3X: median {statistics.median(times) * 1e3:.1f} ms, "
          f"max {max(times) * 1e3:.1f} ms over {len(times)} frames (target <= 30 ms)")


def simulated_calibration(zoom: float, outliers: float = 0.0) -> None:
    bench = open_bench(zoom=zoom, seed=1)
    bench.simulation.set_marker_noise(0.2, outliers, seed=1)
    centre = bench.simulation.calibration_start("N")
    t = time.perf_counter()
    cal = CalibrationRun(bench, "N", centre_um=centre).run()
    wall = time.perf_counter() - t
    um_per_px = bench.rig.optics.um_per_px()
    bench.close()
    cams = ", ".join(f"{c.name} {c.solve.error.rms_px:.3f} px RMS ({len(c.solve.rejected)} rejected)"
                     for c in cal.cameras)
    v = cal.validation
    print(f"simulated calibration of N at {zoom:g}X ({um_per_px:.2f} µm/px), marker noise 0.2 px"
          + (f", {outliers:.0%} wrong frames" if outliers else "") + f": {cams}; validation {v.points} points mean "
          f"{v.mean_um:.2f} µm, max {v.max_um:.2f} µm; wall {wall:.1f} s for {cal.simulated_s:.0f} s of simulated "
          "time (targets at 3X: <= 0.35 px, <= 1.0 / 3.0 µm, <= 60 s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    house_figures()
    dlt_speed()
    marker_speed()
    simulated_calibration(3.0)
    if not args.quick:
        simulated_calibration(3.0, outliers=0.05)
        simulated_calibration(1.0)
        simulated_calibration(7.0)


if __name__ == "__main__":
    main()
