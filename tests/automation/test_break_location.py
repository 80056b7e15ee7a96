"""Where a tensile break lies, from synthetic views with a known answer: the fiber drawn as the simulated
cameras draw it (a thick line with round ends, blurred), N's piece left where it was and S's carried
away along the fiber."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from fibrobot_core.automation.break_location import STEP_UM, locate_break

UM_PER_PX = 2.2
SHAPE = (300, 1400)
START_PX = np.array([100.0, 120.0])  # N's grasp point in the view
HEADING = np.array([np.cos(np.radians(8.0)), np.sin(np.radians(8.0))])  # along the fiber, N to S
SPAN_UM = 1000.0  # N's grasp point to S's, along the fiber


def _px(arc_um):
    return START_PX + np.outer(np.atleast_1d(arc_um) / UM_PER_PX, HEADING)


def _view(pieces_um, width_um: float, seed: int) -> np.ndarray:
    """The fiber's pieces (each (from, to) along the fiber, in µm from N's grasp point, drawn where that
    stretch is) on a dark background, blurred, with sensor noise."""
    radiance = np.full(SHAPE, 30.0, np.float32)
    for a, b in pieces_um:
        (p,), (q,) = _px(a), _px(b)
        cv2.line(radiance, tuple(int(round(v * 16)) for v in p), tuple(int(round(v * 16)) for v in q), 190.0,
                 max(1, int(round(width_um / UM_PER_PX))), cv2.LINE_8, 4)
    radiance = cv2.GaussianBlur(radiance, (0, 0), 1.2)
    noisy = radiance + np.random.default_rng(seed).normal(0.0, 3.0, SHAPE)
    return np.clip(noisy, 0, 255).astype(np.uint8)


def _located(break_um: float, *, width_um: float, moved_um: float = 300.0, gap_um: float = 0.0, seed: int = 0):
    arc = np.arange(0.0, SPAN_UM + 1e-9, STEP_UM)
    path = _px(arc)
    moved = _px(arc + moved_um)
    before = _view([(0.0, SPAN_UM)], width_um, seed)
    # N's piece up to the break where it was, S's from it on carried moved_um further along the fiber
    after = _view([(0.0, break_um - gap_um / 2), (break_um + gap_um / 2 + moved_um, SPAN_UM + moved_um)],
                  width_um, seed + 1)
    return locate_break(before, after, path, moved, arc, jaw_um=200.0)


@pytest.mark.parametrize("break_um", [130.0, 163.0, 431.0, 862.0])
@pytest.mark.parametrize("width_um", [20.0, 45.0])
def test_a_break_is_located_within_a_few_micrometres_whatever_the_fibers_width(break_um, width_um):
    """Each piece shows about half a fiber's width past its broken end; the break is the middle of where both
    show, not the first place S's piece does (that was half a width towards N: 10-25 µm here)."""
    loc = _located(break_um, width_um=width_um)
    assert loc.explained > 0.95
    assert loc.arc_from_n_um == pytest.approx(break_um, abs=5.0)
    assert loc.distance_from_jaw_um == pytest.approx(min(break_um, SPAN_UM - break_um) - 100.0, abs=5.0)
    assert loc.ambiguous_um == pytest.approx(width_um, abs=12.0)  # the pieces overlap by about a width


def test_a_gap_between_the_pieces_puts_the_break_in_its_middle():
    loc = _located(500.0, width_um=30.0, gap_um=80.0)
    assert loc.arc_from_n_um == pytest.approx(500.0, abs=5.0)
    assert loc.ambiguous_um == pytest.approx(80.0 - 30.0, abs=12.0)  # the gap less the ends' spill
