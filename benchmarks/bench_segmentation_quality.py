"""Segmentation quality on generated scenes with ground truth (thesis Table III).

    python benchmarks/bench_segmentation_quality.py [--scenes 10]

Each scene: a 2452 x 2056 8-bit frame at 2.24 µm/px with 20 curly fibers
14-45 µm wide, brightness 40-220 varying up to 3x along each fiber and between
fibers, crossings allowed.  A fiber is found when one object covers >= 50% of
its pixels; broken when two or more objects share it or the largest covers
< 90% of its length; the width error is |measured - true| / true for found,
unbroken fibers alone in their object, with the width of the segmented mask
(measure method 'steps': the distance transform) — the sub-pixel width from
the grey levels does not depend on the mask; bench_length_width.py measures it.
"""

from __future__ import annotations

import argparse

import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.sim.quality import segmentation_quality
from fibrobot_core.sim.render import RenderSettings, render_top_view
from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.vision import SegmentationParams
from fibrobot_core.vision.params import MeasureParams

UM_PER_PX = 2.24
MASK_WIDTH = MeasureParams(method="steps")  # the mask's width: what segmentation decides
METHODS = {
    "iterative threshold + half-max edges (default)": SegmentationParams(),
    "iterative threshold alone (edge_fraction 0)": SegmentationParams(edge_fraction=0.0),
    "global threshold T = 30 (Table V)": SegmentationParams(method="global", global_threshold=30),
}


def run(n_scenes: int, psf_sigma_px: float) -> None:
    frames = []
    for seed in range(n_scenes):
        scene = random_fiber_scene(1000 + seed, n_fibers=20, length_um=(600.0, 1800.0))
        settings = RenderSettings(psf_sigma_px=psf_sigma_px)
        frames.append(render_top_view(scene, um_per_px=UM_PER_PX, seed=seed, settings=settings))
    n_fibers = sum(len(t) for _, t in frames)
    print(f"{n_scenes} scenes, {n_fibers} fibers, optics blur sigma {psf_sigma_px} px")
    print(f"  {'method':<48} {'detection':>9} {'breakage':>9} {'width error':>12} {'(n width)':>10}")
    for name, seg in METHODS.items():
        found = broken = 0
        errors: list[float] = []
        for image, truth in frames:
            q = segmentation_quality(truth, analyze_image(image, um_per_px=UM_PER_PX,
                                                          params=VisionParams(segmentation=seg, measure=MASK_WIDTH)))
            found += q.found
            broken += q.broken
            errors.extend(q.width_errors)
        print(f"  {name:<48} {found / n_fibers:9.3f} {broken / n_fibers:9.3f} "
              f"{100 * np.mean(errors):11.1f}% {len(errors):10d}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=10)
    args = ap.parse_args()
    for sigma in (1.0, 2.0):
        run(args.scenes, sigma)


if __name__ == "__main__":
    main()
