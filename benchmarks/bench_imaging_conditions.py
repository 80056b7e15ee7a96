"""The analysis under a real camera's imaging conditions (issue 15).

    python benchmarks/bench_imaging_conditions.py [--scenes 6] [--method estimate] [--repeats 11]

Generated wet scenes (as bench_wet_grasp.py: 2452 x 2056 frames at
4.49 µm/px, 20 fibers 0.8-3 mm long, 20-45 µm wide, crossings allowed) with
ground truth, each rendered clean and under every condition of
fibrobot_core.sim.imaging_conditions.  Per condition: detection (isolated
fibers found whole as one object of class fiber), breakage, false fibers,
the Jaccard agreement of the graspable set with the clean frame's, and the
median absolute length error of the isolated fibers found whole (definitions
in fibrobot_core.sim.imaging_quality).  Targets: detection >= 0.95,
breakage <= 0.05, no false fibers, Jaccard >= 0.8.  Then the time of each
stage of the whole analysis of bench_vision.py's frame on one core, with
the correction and without.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.params import params_from_mapping
from fibrobot_core.sim.imaging_conditions import CONDITIONS, condition_frame
from fibrobot_core.sim.imaging_quality import condition_quality, jaccard
from fibrobot_core.sim.render import draw_fibers
from fibrobot_core.sim.scene import random_fiber_scene

UM_PER_PX = 4.49
SHAPE = (2056, 2452)


def quality_table(n_scenes: int, params: VisionParams) -> None:
    rows = {c: {"isolated": 0, "whole": 0, "broken": 0, "fibers": 0, "false": 0, "jaccard": [], "length": []}
            for c in CONDITIONS}
    for seed in range(n_scenes):
        h, w = SHAPE
        scene = random_fiber_scene(100 + seed, n_fibers=20, field_um=(w * UM_PER_PX, h * UM_PER_PX),
                                   length_um=(800.0, 3000.0), width_um=(20.0, 45.0), curl_deg_per_mm=40.0)
        radiance, truths = draw_fibers(scene, um_per_px=UM_PER_PX, image_shape=SHAPE)
        clean = None
        for condition in CONDITIONS:
            result = analyze_image(condition_frame(radiance, condition, seed), um_per_px=UM_PER_PX, params=params)
            q = condition_quality(truths, result)
            clean = q if condition == "clean" else clean
            r = rows[condition]
            r["isolated"] += q.n_isolated
            r["whole"] += q.whole
            r["broken"] += q.broken
            r["fibers"] += q.n_fibers
            r["false"] += q.false_fibers
            r["jaccard"].append(jaccard(q.graspable, clean.graspable))
            r["length"].extend(abs(e) for e in q.length_errors)
    print(f"{n_scenes} scenes, method {params.illumination.method!r}")
    print(f"  {'condition':<22} {'detection':>9} {'breakage':>9} {'false':>6} {'Jaccard':>8} {'|length err|':>13}")
    for condition, r in rows.items():
        print(f"  {condition:<22} {r['whole'] / r['isolated']:9.3f} {r['broken'] / r['fibers']:9.3f} "
              f"{r['false']:6d} {np.mean(r['jaccard']):8.2f} {100 * np.median(r['length']):12.2f}%")


def stage_times(repeats: int) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_vision import UM_PER_PX as VISION_UM_PER_PX
    from bench_vision import benchmark_frame

    frame = benchmark_frame()
    print(f"whole analysis of a {frame.shape[1]} x {frame.shape[0]} frame on one core, median of {repeats} (ms)")
    for method in ("none", "estimate"):
        params = params_from_mapping(VisionParams, {"illumination": {"method": method}})
        analyze_image(frame, um_per_px=VISION_UM_PER_PX, params=params)
        times = [analyze_image(frame, um_per_px=VISION_UM_PER_PX, params=params).timings_s for _ in range(repeats)]
        stages = "  ".join(f"{k} {1000 * statistics.median(t[k] for t in times):.1f}" for k in times[0])
        print(f"  method {method:<9} {stages}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--method", default="estimate", choices=("estimate", "none"))
    ap.add_argument("--repeats", type=int, default=11)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    quality_table(args.scenes, params_from_mapping(VisionParams, {"illumination": {"method": args.method}}))
    stage_times(args.repeats)


if __name__ == "__main__":
    main()
