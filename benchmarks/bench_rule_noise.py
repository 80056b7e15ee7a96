"""The wet rules' measurement noise: how much each rule's value moves when
the same fiber lies differently on the pixel grid.

    python benchmarks/bench_rule_noise.py [--scenes 30]

Scenes from ``tests/independent_scenes.py`` (no code shared with the
simulator): 1200 x 1000 frames at 4.49 µm/px, 8 fibers 0.8-3 mm long each
(crossings allowed; only single fibers inside the frame are measured).  Each
scene is seen in 12 ways: the four 90-degree rotations of the frame (np.rot90)
of three renderings — as placed, shifted by one pixel, and shifted by half a
pixel in both directions — each with its own sensor noise.  A fiber found as
one fiber in all 12 is measured on the same grid of endings (e1, e2 from
200 to 400 µm every 20 µm, from the same physical tip) in each:
``middle_length``, ``straightness``, ``fold`` per pair; ``length`` per fiber;
``clearance`` at each grasp point where something is within 300 µm.  The
noise of a rule = the 95th percentile, over those cells, of the range (max -
min) of its value across the 12 views — the slack a value needs so that the
rule decides alike in every view (WetGraspParams' noise_* defaults).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.analysis import analyze_image  # noqa: E402
from fibrobot_core.grasp.params import WetGraspParams  # noqa: E402
from fibrobot_core.grasp.repeatability import rot90_point_back  # noqa: E402
from fibrobot_core.grasp.wet import ClearanceProbe, rule_values, wet_centerline  # noqa: E402
from tests.independent_scenes import random_scene, render  # noqa: E402

UM_PER_PX = 4.49
SHAPE = (1000, 1200)
SHIFTS = ((0.0, 0.0), (1.0, 0.0), (0.5, 0.5))
ENDINGS = np.arange(200.0, 400.0 + 1e-9, 20.0)
RULES = ("length", "middle_length", "straightness", "fold", "clearance")


def views(seed: int):
    """(k, shift, result, frame shape) for the 12 views of one scene."""
    scene = random_scene(seed, n_fibers=8, field_um=(SHAPE[1] * UM_PER_PX, SHAPE[0] * UM_PER_PX))
    for n, shift in enumerate(SHIFTS):
        image = render(scene, um_per_px=UM_PER_PX, seed=100 * seed + n, shift_px=shift)
        for k in range(4):
            rotated = np.ascontiguousarray(np.rot90(image, k))
            yield k, np.asarray(shift), analyze_image(rotated, um_per_px=UM_PER_PX), rotated.shape


def measure_scene(seed: int, p: WetGraspParams, ranges: dict[str, list[float]]) -> int:
    """Adds the ranges of one scene's fibers to ``ranges``; returns how many fibers were measured."""
    per_view = []
    for k, shift, result, shape in views(seed):
        probe = ClearanceProbe(result.objects + result.debris, shape, 2 * p.jaw_clearance_um / UM_PER_PX)
        fibers = []
        for o in result.objects:
            if o.object_class != "fiber" or o.touches_border:
                continue
            pts, s = wet_centerline(o, UM_PER_PX, p)
            if s[-1] < 2 * ENDINGS[-1] + p.l_min_um:
                continue
            back = rot90_point_back(pts, k, shape) - shift  # the scene's pixels, as placed
            fibers.append((o.id, pts, s, back, probe))
        per_view.append(fibers)
    measured = 0
    tol = 60.0 / UM_PER_PX
    for _fid, _pts0, s0, back0, _ in per_view[0]:
        mid0 = back0[len(back0) // 2]
        same = []
        for fibers in per_view:
            match = [f for f in fibers if np.hypot(*(f[3][len(f[3]) // 2] - mid0)) <= tol
                     and abs(f[2][-1] - s0[-1]) < 100.0]
            if len(match) != 1:
                break
            same.append(match[0])
        if len(same) != len(per_view):
            continue
        measured += 1
        values = {r: [] for r in RULES}
        for oid, pts, s, back, probe in same:
            if np.hypot(*(back[0] - back0[-1])) < np.hypot(*(back[0] - back0[0])):
                pts, s, back = pts[::-1], s[-1] - s[::-1], back[::-1]  # the same tip first
            v = rule_values(pts, s, p, ENDINGS, ENDINGS)
            values["length"].append(np.array([s[-1]]))
            for r in ("middle_length", "straightness", "fold"):
                values[r].append(v[r].ravel())
            clear = [probe.distance(q, oid) * UM_PER_PX for q in np.vstack([v["B"], v["E"]])]
            values["clearance"].append(np.array(clear))
        for r in RULES:
            stack = np.vstack(values[r])
            spread = stack.max(axis=0) - stack.min(axis=0)
            if r == "clearance":  # only where something is near enough to matter
                spread = spread[stack.max(axis=0) < 2 * p.jaw_clearance_um]
            ranges[r].extend(spread.tolist())
    return measured


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=30)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    p = WetGraspParams()
    ranges: dict[str, list[float]] = {r: [] for r in RULES}
    fibers = sum(measure_scene(3000 + seed, p, ranges) for seed in range(args.scenes))
    print(f"rule noise over 4 rotations x 3 renderings ({args.scenes} scenes, {fibers} fibers measured)")
    print(f"  {'rule':<15} {'cells':>7} {'median range':>13} {'p95 range':>10} {'max':>8}   default")
    defaults = {"length": p.noise_length_um, "middle_length": p.noise_middle_length_um,
                "straightness": p.noise_straightness_deg, "fold": p.noise_fold_deg,
                "clearance": p.noise_clearance_um}
    for r in RULES:
        a = np.asarray(ranges[r])
        unit = "deg" if r in ("straightness", "fold") else "µm"
        if not len(a):
            print(f"  {r:<15} {0:>7}")
            continue
        print(f"  {r:<15} {len(a):>7} {np.median(a):>10.2f} {unit:<3}{np.percentile(a, 95):>7.2f} {unit:<3}"
              f"{a.max():>6.2f}   {defaults[r]:g} {unit}")


if __name__ == "__main__":
    main()
