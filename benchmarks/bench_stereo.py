"""Stereo reconstruction figures (issue 6), both methods side by side.

    python benchmarks/bench_stereo.py [--scenes 4] [--orientations 16]

On the simulated rig (Fibrobot II's tilted views at 2X, 2.24 µm/px, the
true camera matrices): per fiber seen whole in both views, the mean and max
distance of the reconstruction from the true centerline (no alignment), the
coverage (share of the truth within 30 µm), the mismatch rate
(correspondences triangulating > 25 µm from the truth) and the time; the
same fiber at 16 rotary-stage angles, reconstructions rotated back by the
stage angle, spread about the first; and Fabbri & Kimia's synthetic curves
(views 0 and 1, 0.5 px noise); bonds: time, fiber errors, bond point.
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

from fibrobot_core.calibration import triangulate  # noqa: E402
from fibrobot_core.errors import BadInputError  # noqa: E402
from fibrobot_core.sim.dry_scene import random_dry_scene  # noqa: E402
from fibrobot_core.sim.stage import inverse_stage_transform, stage_transform  # noqa: E402
from fibrobot_core.stereo import reconstruct_curve  # noqa: E402
from fibrobot_core.stereo.compare import _point_to_curve, compare_curves  # noqa: E402
from tests.stereo.sim_views import simulated_views, true_fiber_paths  # noqa: E402
from tests.stereo.synthcurves import load_synthcurves  # noqa: E402

METHODS = ("epipolar", "curvature")


def views(scene, seed, angle_deg=0.0):
    return simulated_views(scene, seed=seed, mode="dry-fiber", angle_deg=angle_deg)


def score(Ps, paths, truth_um, method: str):
    """(mean, max, coverage, mismatch rate, seconds, presented as good) of one
    reconstruction against the truth, or None when it was refused."""
    t = time.perf_counter()
    try:
        r = reconstruct_curve(Ps[0], Ps[1], *paths, method=method)
    except BadInputError:
        return None
    dt = time.perf_counter() - t
    c = compare_curves(r.centerline_um, truth_um)
    X = triangulate(Ps, [r.correspondences[:, 0], r.correspondences[:, 1]])
    mismatch = float(np.mean(_point_to_curve(X, truth_um) > 25.0))
    return (c.mean_um, c.max_um, c.coverage, mismatch, dt, r.reason is None)


def accuracy(n_scenes: int) -> None:
    rows = {m: [] for m in METHODS}
    for seed in range(n_scenes):
        scene = random_dry_scene(10 + seed, n_bonds=0, n_fibers=8, n_debris=4)
        Ps, results, _axis = views(scene, seed)
        for fiber in scene.fibers:
            paths = true_fiber_paths(Ps, results, fiber.centerline_um)
            if paths is None:
                continue
            for m in METHODS:
                rows[m].append(score(Ps, paths, fiber.centerline_um, m))
    print(f"simulated rig, 2X (2.24 µm/px), {n_scenes} dry scenes, fibers seen whole in both views:")
    for m in METHODS:
        done = [r for r in rows[m] if r is not None]
        for label, sel in (("presented as good", [r for r in done if r[5]]),
                           ("flagged (reason given)", [r for r in done if not r[5]])):
            if not sel:
                print(f"  {m:<9} {label}: none")
                continue
            a = np.array(sel, dtype=float)
            print(f"  {m:<9} {label}: {len(sel)} fibers: mean error {a[:, 0].mean():.2f} µm (worst fiber "
                  f"{a[:, 0].max():.2f}), max {a[:, 1].max():.1f} µm (median fiber {np.median(a[:, 1]):.1f}), "
                  f"coverage min {a[:, 2].min():.3f}, mismatch rate {100 * a[:, 3].mean():.2f}%, "
                  f"time median {1000 * np.median(a[:, 4]):.1f} ms, max {1000 * a[:, 4].max():.1f} ms")
        print(f"  {m:<9} refused (too inconsistent to build): {len(rows[m]) - len(done)}")
    print("  targets: mean <= 10 µm, max <= 30 µm, coverage >= 0.95, mismatch <= 1%, <= 50 ms a fiber")


def orientations(n: int) -> None:
    scene = random_dry_scene(21, n_bonds=0, n_fibers=4, n_debris=0, field_um=(3000.0, 2600.0))
    spreads = {m: [] for m in METHODS}
    for fi in range(len(scene.fibers)):
        recs = {m: [] for m in METHODS}
        for k in range(n):
            angle = -180.0 + 360.0 * k / n
            Ps, results, axis = views(scene, 1, angle) if fi == 0 or k not in _cache else _cache[k]
            _cache[k] = (Ps, results, axis)
            truth = stage_transform(scene.fibers[fi].centerline_um, angle_deg=angle, axis_um=axis)
            paths = true_fiber_paths(Ps, results, truth)
            if paths is None:
                break
            for m in METHODS:
                try:
                    r = reconstruct_curve(Ps[0], Ps[1], *paths, method=m)
                except BadInputError:
                    continue
                recs[m].append(inverse_stage_transform(r.centerline_um, angle_deg=angle, axis_um=axis))
        for m in METHODS:
            if len(recs[m]) == n:
                spreads[m].append(np.mean([np.mean(_point_to_curve(c, recs[m][0])) for c in recs[m][1:]]))
    print(f"the same fibers at {n} rotary-stage angles, rotated back by the stage angle (target <= 10 µm):")
    for m in METHODS:
        if spreads[m]:
            print(f"  {m:<9} {len(spreads[m])} fibers in all {n}: mean spread {np.mean(spreads[m]):.2f} µm "
                  f"(worst fiber {np.max(spreads[m]):.2f})")


_cache: dict = {}


def after_alignment(n_scenes: int) -> None:
    """Every fiber turned north-south by the stage (SPEC 6.5: the grasp line
    along the grippers' common Y axis; here the fiber's end-to-end line),
    then reconstructed: what the automation sees after aligning."""
    from fibrobot_core.grasp.alignment import alignment_angle_deg

    rows = {m: [] for m in METHODS}
    for seed in range(n_scenes):
        scene = random_dry_scene(10 + seed, n_bonds=0, n_fibers=8, n_debris=4)
        for fiber in scene.fibers:
            c = fiber.centerline_um
            angle = alignment_angle_deg(c[0], c[-1])
            Ps, results, axis = views(scene, seed, angle)
            truth = stage_transform(c, angle_deg=angle, axis_um=axis)
            paths = true_fiber_paths(Ps, results, truth)
            if paths is None:
                continue
            for m in METHODS:
                rows[m].append(score(Ps, paths, truth, m))
    print(f"after turning each fiber north-south by the stage ({n_scenes} scenes):")
    for m in METHODS:
        done = [r for r in rows[m] if r is not None]
        a = np.array(done, dtype=float)
        print(f"  {m:<9} {len(done)} fibers, {int(a[:, 5].sum())} presented as good: mean error {a[:, 0].mean():.2f} "
              f"µm (worst fiber {a[:, 0].max():.2f}), max {a[:, 1].max():.1f} µm, coverage min {a[:, 2].min():.3f}, "
              f"mismatch rate {100 * a[:, 3].mean():.2f}%")


def bonds(n_scenes: int) -> None:
    """Each generated bond found in both views: reconstruction time, both
    fibers' errors against the truth, and the bond point's distance."""
    from fibrobot_core.calibration import project
    from fibrobot_core.stereo.bond import reconstruct_bond

    times, errors, point_xy, failed = [], [], [], 0
    for seed in range(n_scenes):
        scene = random_dry_scene(40 + seed, n_bonds=3, n_fibers=2, n_debris=2)
        Ps, results, _axis = simulated_views(scene, seed=seed, mode="bond")
        for bond in scene.bonds:
            objs = []
            for P, r in zip(Ps, results):
                c = project(P, np.array([bond.crossing_um]))[0]
                near = [o for o in r.objects if o.object_class == "bond" and not o.touches_border
                        and np.linalg.norm(np.asarray(o.branch_points_px).mean(axis=0) - c) < 20.0]
                objs.append(near[0] if near else None)
            if None in objs:
                continue
            t = time.perf_counter()
            try:
                rec = reconstruct_bond(Ps[0], Ps[1], *objs)
            except BadInputError:
                failed += 1
                continue
            times.append(time.perf_counter() - t)
            truths = [scene.fibers[bond.primary].centerline_um, scene.fibers[bond.secondary].centerline_um]
            for fiber in rec.fibers:
                errors.append(min((compare_curves(fiber.centerline_um, tr) for tr in truths),
                                  key=lambda c: c.mean_um))
            point_xy.append(float(np.hypot(*(rec.bond_point_um - bond.crossing_um)[:2])))
    mean = np.array([e.mean_um for e in errors])
    print(f"bonds seen in both views ({n_scenes} scenes): {len(times)} reconstructed, {failed} refused; "
          f"fiber mean error {mean.mean():.2f} µm (worst {mean.max():.2f}), "
          f"max {max(e.max_um for e in errors):.1f} µm; "
          f"bond point within {max(point_xy):.1f} µm in XY; time median {1000 * np.median(times):.1f} ms, "
          f"max {1000 * np.max(times):.1f} ms (target <= 100 ms)")


def synthcurves() -> None:
    shared = ROOT.parent / "shared" / "data"
    curves, Ps, proj = load_synthcurves(shared, (0, 1))
    rng = np.random.default_rng(0)
    print("Fabbri & Kimia synthetic curves, views 0 + 1, 0.5 px noise (one pixel ~ 0.43 scene units):")
    for m in METHODS:
        means, maxes, refused, times = [], [], 0, []
        for i, c in enumerate(curves):
            if len(c) < 80:
                continue
            p1 = proj[0][i] + rng.normal(0, 0.5, proj[0][i].shape)
            p2 = proj[1][i] + rng.normal(0, 0.5, proj[1][i].shape)
            t = time.perf_counter()
            try:
                r = reconstruct_curve(Ps[0], Ps[1], p1, p2, method=m, max_step_um=0.5, k_um=2.0, w_um=1.0)
            except BadInputError:
                refused += 1
                continue
            times.append(time.perf_counter() - t)
            cmp = compare_curves(r.centerline_um, c, cover_um=1.0)
            means.append(cmp.mean_um)
            maxes.append(cmp.max_um)
        print(f"  {m:<9} {len(means)} curves ({refused} refused): median of mean errors {np.median(means):.3f}, "
              f"median max {np.median(maxes):.3f} scene units; {1000 * statistics.median(times):.1f} ms a curve")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--orientations", type=int, default=16)
    args = ap.parse_args()
    accuracy(args.scenes)
    after_alignment(args.scenes)
    orientations(args.orientations)
    bonds(args.scenes)
    synthcurves()


if __name__ == "__main__":
    main()
