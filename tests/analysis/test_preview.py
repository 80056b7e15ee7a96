"""The counts of the imaging setup wizard's preview."""

from __future__ import annotations

import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.analysis.preview import preview_counts
from fibrobot_core.vision import SegmentationParams
from tests.vision.drawing import frame, stroke, to_uint8


def _fiber_with_a_dim_middle():
    img = frame((200, 420))
    canvas = frame((200, 420), noise=0.0, background=0)
    pts = [(20 + i * 20, 100) for i in range(20)]
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        stroke(canvas, [a, b], 9, 190 if i < 9 or i > 11 else 55)
    return to_uint8(np.maximum(img, canvas))


def test_the_preview_counts_a_fiber_broken_by_too_high_a_threshold():
    image = _fiber_with_a_dim_middle()
    iterative = VisionParams()
    counts = preview_counts(image, analyze_image(image, um_per_px=2.0, params=iterative), iterative)
    assert (counts.objects, counts.fibers, counts.broken) == (1, 1, 0)
    too_high = VisionParams(segmentation=SegmentationParams(method="global", global_threshold=100, t_low=20))
    counts = preview_counts(image, analyze_image(image, um_per_px=2.0, params=too_high), too_high)
    assert counts.objects == 2 and counts.broken == 1
    assert "2 objects" in counts.summary() and "1 broken" in counts.summary()
