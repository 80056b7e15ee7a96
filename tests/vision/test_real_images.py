"""The pipeline on real fiber images of ../shared/data (no ground truth for
paper fibers exists; CurveAlign/CT-FIRE's per-fiber output is the nearest)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.vision import SegmentationParams, SkeletonParams
from fibrobot_core.vision.frames import as_grey_frame, read_image

# SHG collagen at the images' own scale: short fibers, so a small debris size
SHG_PARAMS = VisionParams(
    segmentation=SegmentationParams(max_debris_diameter_px=20),
    skeleton=SkeletonParams(max_spur_um=6.0),
)


def test_widths_agree_with_ct_fire_on_shg_collagen(shared_data):
    folder = shared_data / "fibers" / "curvelets"
    frame, _ = as_grey_frame(read_image(folder / "2B_D9_ROI1.tif"))
    result = analyze_image(frame, um_per_px=1.0, params=SHG_PARAMS)
    with open(folder / "2B_D9_ROI1_fibFeatures.csv") as f:
        ct_fire_widths = [float(row[8]) for row in csv.reader(f)]  # f9: width, px
    ours = np.median([o.width_um for o in result.objects])
    assert ours == pytest.approx(np.median(ct_fire_widths), rel=0.3)
    assert sum(o.object_class == "fiber" for o in result.objects) >= 10


def test_every_fiber_path_lies_on_its_mask_and_skeleton(shared_data):
    frame, _ = as_grey_frame(read_image(shared_data / "fibers" / "curvelets" / "1B-a1.tif"))
    result = analyze_image(frame, um_per_px=1.0, params=SHG_PARAMS)
    fibers = [o for o in result.objects if o.object_class == "fiber"]
    assert len(fibers) >= 10
    for o in fibers:
        u0, v0, _, _ = o.bbox_px
        rows, cols = o.path_px[:, 1] - v0, o.path_px[:, 0] - u0
        assert o.mask[rows, cols].all() and o.skeleton[rows, cols].all()
        assert o.length_px >= np.hypot(*(o.path_px[-1] - o.path_px[0]))
