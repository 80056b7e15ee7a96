"""What applying the calibration's radial distortion is worth (issue 16):
two synthetic Fibrobot II views seen through a lens that moves the image
corners by a known amount, calibrated on the run's volume and its sweep
across the view (at the given marker noise); the triangulation error over a
validation cuboid that covers most of the view, with the matrices alone and
with the estimated distortion applied.

    python benchmarks/bench_distortion.py [--noise-px 0.2] [--trials 5]
    python benchmarks/bench_distortion.py --rig   # the simulated rig: 6 px lens, full-grid jaws, N at 3X
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.calibration import dlt, estimate_radial_distortion, project, triangulate  # noqa: E402
from fibrobot_core.calibration.distortion import RadialModel, undistort_points  # noqa: E402
from fibrobot_core.calibration.run import grid_points  # noqa: E402
from fibrobot_core.sim.optics import fibrobot2_cameras  # noqa: E402

SHAPE = (2056, 2452)
CENTRE = ((SHAPE[1] - 1) / 2, (SHAPE[0] - 1) / 2)
UM_PER_PX = 1.5  # zoom 3X


def trial(corner_px: float, noise_px: float, seed: int) -> dict:
    cams = fibrobot2_cameras(um_per_px=UM_PER_PX, look_at_um=(2000.0, 1700.0, 0.0), seed=seed)
    lens = RadialModel(corner_px / float(np.hypot(*CENTRE)) ** 3, 0.0, CENTRE)
    volume = grid_points((2000.0, 1700.0, 0.0), (1070.0, 1070.0, 100.0), (5, 5, 4))
    sweep = grid_points((2000.0, 1700.0, 0.0), (SHAPE[1] * UM_PER_PX - 1300.0, SHAPE[0] * UM_PER_PX - 1300.0, 0.0),
                        (5, 5, 1))
    X = np.vstack([volume, sweep])
    test = grid_points((2000.0, 1700.0, 20.0), (SHAPE[1] * UM_PER_PX - 1000.0, SHAPE[0] * UM_PER_PX - 1000.0, 80.0),
                       (8, 8, 3))
    rng = np.random.default_rng(seed)
    seen = [lens.distort(project(c.P, X)) + rng.normal(0, noise_px, (len(X), 2)) for c in cams]
    views = [lens.distort(project(c.P, test)) + rng.normal(0, noise_px, (len(test), 2)) for c in cams]
    found = [estimate_radial_distortion(uv, X, SHAPE) for uv in seen]
    plain = triangulate([dlt(uv[:len(volume)], volume) for uv in seen], views, refine=True)
    models = [f.model if f.applied else None for f in found]
    matrices = [dlt(undistort_points(m, uv[:len(volume)]), volume) for m, uv in zip(models, seen)]
    applied = triangulate(matrices, [undistort_points(m, v) for m, v in zip(models, views)], refine=True)
    e0, e1 = (np.linalg.norm(p - test, axis=1) for p in (plain, applied))
    return {"estimated_px": np.mean([f.max_shift_px for f in found]), "applied": all(f.applied for f in found),
            "mean0": e0.mean(), "max0": e0.max(), "mean1": e1.mean(), "max1": e1.max()}


def on_the_rig(lens_px: float = 6.0) -> None:
    """N calibrated on the simulated rig whose lenses distort and whose jaws carry the full grid; points
    across 80 % of the view (as the simulator's true lens shows them) triangulated and put on their height."""
    from dataclasses import replace

    from fibrobot_core.automation.frames import RigFrames
    from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
    from fibrobot_core.calibration.store import calibration_document, calibration_from_document
    from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
    from fibrobot_core.station.bench import open_bench

    profile = with_ideal_cameras(load_profile(ROOT / "fibrobot_core" / "hardware" / "rigs" / "fibrobot2_sim.toml"))
    profile = replace(profile, marker=replace(profile.marker, missing_corner=False),
                      cameras=tuple(replace(c, simulated=replace(c.simulated, radial_distortion_px=lens_px))
                                    for c in profile.cameras))
    settings = CalibrationSettings(grid=(4, 4, 3), validation=(3, 3, 2),
                                   rotary_angles_deg=(-10.0, -5.0, 0.0, 5.0, 10.0))
    bench = open_bench(profile, zoom=3.0, seed=3)
    try:
        bench.simulation.set_marker_noise(0.1, seed=3)
        cal = CalibrationRun(bench, "N", settings, centre_um=bench.simulation.calibration_start("N")).run()
        for c in cal.cameras:
            print(f"{c.name}: {c.distortion.verdict()}; {c.solve.error.rms_px:.3f} px RMS")
        print(f"validation {cal.validation.mean_um:.2f} µm mean, {cal.validation.max_um:.2f} µm max")
        sim = bench.simulation
        h, w = sim.geometry[0].image_shape
        um = sim.um_per_px
        xs = sim.field_centre_um[0] + np.linspace(-0.4, 0.4, 5) * w * um
        ys = sim.field_centre_um[1] + np.linspace(-0.4, 0.4, 5) * h * um
        stage = np.array([(x, y, 50.0) for x in xs for y in ys])
        truth = sim.truth_in_manipulator_frame("N", stage)
        seen = [g.project(stage) for g in sim.geometry]
        for applied in (True, False):
            doc = calibration_document(cal, profile=bench.profile)
            for cam in doc["cameras"]:
                cam["distortion"]["applied"] = cam["distortion"]["applied"] and applied
            frames = RigFrames.from_calibrations({"N": calibration_from_document(doc)},
                                                 replace(bench.profile, glass_z_um={"N": 0.0}))
            f = frames["N"]
            xyz = triangulate(list(f.matrices), [f.ideal(k, seen[k]) for k in range(2)], refine=True)
            plane = frames.backproject("N", seen[0], truth[:, 2] - f.glass_z_um)
            e3 = np.linalg.norm(xyz - truth, axis=1)
            e2 = np.linalg.norm(plane[:, :2] - truth[:, :2], axis=1)
            print(f"distortion {'applied' if applied else 'left out'}: "
                  f"triangulated {e3.mean():.2f} / {e3.max():.2f} µm, "
                  f"on the known height {e2.mean():.2f} / {e2.max():.2f} µm (mean / max)")
    finally:
        bench.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise-px", type=float, default=0.2)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--rig", action="store_true", help="the simulated rig's figures instead")
    args = ap.parse_args()
    if args.rig:
        on_the_rig()
        return
    print(f"zoom 3X ({UM_PER_PX} µm/px), marker noise {args.noise_px} px, {args.trials} trials, "
          "validation 8 x 8 x 3 over the view less 1 mm")
    print("corner shift | estimated | applied | mean / max error, matrices alone | distortion applied (µm)")
    for corner in (0.0, 1.0, 2.0, 4.0, 8.0):
        rows = [trial(corner, args.noise_px, s) for s in range(args.trials)]
        avg = {k: float(np.mean([r[k] for r in rows])) for k in rows[0] if k != "applied"}
        share = sum(r["applied"] for r in rows)
        print(f"{corner:5.1f} px | {avg['estimated_px']:5.2f} px | {share}/{len(rows)} | "
              f"{avg['mean0']:.2f} / {avg['max0']:.2f} | {avg['mean1']:.2f} / {avg['max1']:.2f}")


if __name__ == "__main__":
    main()
