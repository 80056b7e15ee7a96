"""The jaw marker tracker: any rotation, 0.5x-2x scale, sub-pixel, and
"not found" rather than a guess."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from fibrobot_core.calibration.marker_pattern import MarkerPattern
from fibrobot_core.calibration.marker_tracker import find_markers, track_marker
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.markers import JawMarker

NOMINAL_UM_PER_PX = 1.5  # zoom 3X: a 250 µm pitch is 167 px


def _frame(markers, um_per_px, seed=0, shape=(2056, 2452)):
    img = np.full(shape, 10, np.uint8)
    for m in markers:
        m.draw(img, lambda p: np.asarray(p)[:, :2] / um_per_px, um_per_px)
    img = cv2.GaussianBlur(img, (0, 0), 1.0)
    noise = np.random.default_rng(seed).normal(0, 2.5, shape)
    return np.clip(img + noise, 0, 255).astype(np.uint8)


def _marker_centred_at(centre_um, heading_deg, pattern=None):
    pattern = pattern or MarkerPattern()
    a = np.radians(heading_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    half = np.array([(pattern.cols - 1) * pattern.pitch_um / 2, (pattern.rows - 1) * pattern.pitch_um / 2])
    o = np.asarray(centre_um) - R @ half
    return JawMarker(origin_um=(o[0], o[1], 0.0), heading_deg=heading_deg, pattern=pattern)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 163.0, 201.0, 270.0, 333.0])
@pytest.mark.parametrize("scale", [0.5, 1.0, 2.0])
def test_designated_dot_found_at_any_rotation_and_scale(heading_deg, scale):
    um_per_px = NOMINAL_UM_PER_PX / scale
    centre = np.array([1226.0, 1028.0]) * um_per_px + [123.0, -77.0]
    marker = _marker_centred_at(centre, heading_deg)
    found = track_marker(_frame([marker], um_per_px, seed=int(heading_deg)))
    assert found is not None
    truth = marker.designated_um()[:2] / um_per_px
    assert np.hypot(*(np.array(found.designated_px) - truth)) < 0.2  # sub-pixel
    assert found.confidence > 0.8
    assert found.pitch_px == pytest.approx(250.0 / um_per_px, rel=0.05)
    assert (found.heading_deg - heading_deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1.0)


def test_nothing_in_view_is_not_found():
    assert track_marker(_frame([], 1.5)) is None
    assert find_markers(np.zeros((100, 100), np.uint8)) == []


def test_a_marker_cut_by_the_image_border_is_not_found():
    marker = _marker_centred_at((30.0, 1500.0), 0.0)  # half of it left of the frame
    assert track_marker(_frame([marker], 1.5)) is None


def test_a_mirrored_pattern_is_not_taken_for_the_marker():
    class Mirrored(JawMarker):
        def _to_stage(self, local):
            return super()._to_stage(local * [1.0, -1.0])

    marker = Mirrored(origin_um=(1800.0, 1600.0, 0.0), heading_deg=20.0)
    assert track_marker(_frame([marker], 1.5)) is None


def test_two_markers_need_a_hint_and_the_hint_picks_the_nearer():
    a = _marker_centred_at((900.0, 1500.0), 10.0)
    b = _marker_centred_at((2900.0, 1500.0), 190.0)
    img = _frame([a, b], 1.5)
    assert len(find_markers(img)) == 2
    assert track_marker(img) is None  # which jaw? not a guess
    near_b = b.designated_um()[:2] / 1.5
    found = track_marker(img, near_px=tuple(near_b + 30.0))
    assert np.hypot(*(np.array(found.designated_px) - near_b)) < 0.2


def test_a_square_grid_is_oriented_by_its_missing_corner_and_handedness():
    pattern = MarkerPattern(rows=4, cols=4)
    marker = _marker_centred_at((1800.0, 1500.0), 125.0, pattern)
    found = track_marker(_frame([marker], 1.5), MarkerPattern(rows=4, cols=4))
    assert np.hypot(*(np.array(found.designated_px) - marker.designated_um()[:2] / 1.5)) < 0.2


def test_bad_images_are_named():
    with pytest.raises(BadInputError, match="2D grey image"):
        find_markers(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(BadInputError, match="2D grey image"):
        find_markers(np.zeros((0, 0), np.uint8))


FULL = MarkerPattern(missing_corner=False)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 163.0, 201.0, 270.0, 333.0])
def test_a_full_grid_is_oriented_by_the_jaw_direction(heading_deg):
    """The thesis's full dot grid: its 180-degree twin is told apart by the way the jaw points (the pattern's
    +y, its column axis turned 90 degrees towards +v), known within tens of degrees."""
    marker = _marker_centred_at((1800.0, 1500.0), heading_deg, FULL)
    image = _frame([marker], 1.5, seed=int(heading_deg))
    truth = marker.designated_um()[:2] / 1.5
    for off in (-40.0, 0.0, 40.0):
        found = track_marker(image, FULL, jaw_heading_deg=heading_deg + 90.0 + off)
        assert found is not None and np.hypot(*(np.array(found.designated_px) - truth)) < 0.2
        assert len(found.dots_px) == 12
    # the jaw said to point the other way: the grid's twin, whose (0, 1) is another dot
    twin = track_marker(image, FULL, jaw_heading_deg=heading_deg - 90.0)
    assert twin is not None and np.hypot(*(np.array(twin.designated_px) - truth)) > 100.0
    # across the grid: which way is not known, so not found rather than a guess
    assert track_marker(image, FULL, jaw_heading_deg=heading_deg) is None


def test_a_full_grid_needs_the_jaw_direction_and_is_not_the_missing_corner_grid():
    marker = _marker_centred_at((1800.0, 1500.0), 20.0, FULL)
    image = _frame([marker], 1.5)
    with pytest.raises(BadInputError, match="jaw_heading_deg"):
        track_marker(image, FULL)
    assert track_marker(image) is None  # the missing-corner pattern: twelve dots are not it
    cornered = _frame([_marker_centred_at((1800.0, 1500.0), 20.0)], 1.5)
    assert track_marker(cornered, FULL, jaw_heading_deg=110.0) is None  # nor eleven the full grid


def test_a_square_full_grid_takes_the_quarter_turn_nearest_the_jaw():
    pattern = MarkerPattern(rows=4, cols=4, missing_corner=False)
    marker = _marker_centred_at((1800.0, 1500.0), 125.0, pattern)
    image = _frame([marker], 1.5)
    truth = marker.designated_um()[:2] / 1.5
    found = track_marker(image, pattern, jaw_heading_deg=215.0 + 30.0)
    assert np.hypot(*(np.array(found.designated_px) - truth)) < 0.2
    other = track_marker(image, pattern, jaw_heading_deg=215.0 + 90.0)
    assert np.hypot(*(np.array(other.designated_px) - truth)) > 100.0
