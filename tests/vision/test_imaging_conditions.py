"""The analysis holds under a real camera's imaging conditions (issue 15):
on small generated wet scenes, each condition of
:mod:`fibrobot_core.sim.imaging_conditions` against the clean frame."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.params import params_from_mapping
from fibrobot_core.sim.imaging_conditions import CONDITIONS, condition_frame
from fibrobot_core.sim.imaging_quality import condition_quality, jaccard
from fibrobot_core.sim.render import draw_fibers
from fibrobot_core.sim.scene import random_fiber_scene

UM_PER_PX = 4.49
SHAPE = (700, 820)
SEEDS = (1, 5, 8, 14)  # 18 isolated fibers, 15 graspable in the clean frames


@pytest.fixture(scope="module")
def scenes():
    out = []
    for seed in SEEDS:
        h, w = SHAPE
        scene = random_fiber_scene(seed, n_fibers=6, field_um=(w * UM_PER_PX, h * UM_PER_PX),
                                   length_um=(800.0, 2000.0), width_um=(20.0, 45.0), curl_deg_per_mm=40.0)
        out.append((seed, *draw_fibers(scene, um_per_px=UM_PER_PX, image_shape=SHAPE)))
    return out


def _qualities(scenes, condition, params=None):
    out = []
    for seed, radiance, truths in scenes:
        clean = analyze_image(condition_frame(radiance, "clean", seed), um_per_px=UM_PER_PX, params=params)
        result = analyze_image(condition_frame(radiance, condition, seed), um_per_px=UM_PER_PX, params=params)
        out.append((condition_quality(truths, clean), condition_quality(truths, result)))
    return out


@pytest.mark.parametrize("condition", [c for c in CONDITIONS if c != "clean"])
def test_the_analysis_holds_under_each_imaging_condition(scenes, condition):
    pairs = _qualities(scenes, condition)
    n_isolated = sum(q.n_isolated for _, q in pairs)
    assert n_isolated >= 15
    assert sum(len(c.graspable) for c, _ in pairs) >= 12  # the clean frames have fibers to choose
    detection = sum(q.whole for _, q in pairs) / n_isolated
    breakage = sum(q.broken for _, q in pairs) / sum(q.n_fibers for _, q in pairs)
    assert detection >= 0.95, condition
    assert breakage <= 0.05, condition
    assert sum(q.false_fibers for _, q in pairs) == 0, condition
    assert np.mean([jaccard(q.graspable, c.graspable) for c, q in pairs]) >= 0.8, condition
    errors = np.concatenate([q.length_errors for _, q in pairs])
    assert np.median(np.abs(errors)) <= 0.01, condition  # tip to tip, as the fibers were drawn


def test_without_correction_an_uneven_backlight_defeats_the_analysis(scenes):
    """The condition is a real test: uncorrected, the rising background merges
    the right of the frame into one object."""
    none = params_from_mapping(VisionParams, {"illumination": {"method": "none"}})
    pairs = _qualities(scenes, "uneven backlight", none)
    assert sum(q.whole for _, q in pairs) / sum(q.n_isolated for _, q in pairs) < 0.5
