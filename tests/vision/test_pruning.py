"""Spur pruning (SPEC 3.3) on hand-made skeletons, the behaviour of thesis Fig. 12."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision import end_and_branch_points, prune


def skeleton(shape, *segments):
    """Draw 1-px horizontal/vertical segments: ((r0, c0), (r1, c1)) inclusive."""
    s = np.zeros(shape, bool)
    for (r0, c0), (r1, c1) in segments:
        s[min(r0, r1) : max(r0, r1) + 1, min(c0, c1) : max(c0, c1) + 1] = True
    return s


def points(arr):
    return sorted(map(tuple, arr.tolist()))


MAIN = ((10, 2), (10, 37))


def test_short_spur_removed_main_branch_and_its_ends_kept():
    s = skeleton((16, 40), MAIN, ((6, 20), (9, 20)))  # spur of 4 px
    out = prune(s, 6)
    assert np.array_equal(out, skeleton((16, 40), MAIN))
    ends, branches = end_and_branch_points(out)
    assert points(ends) == [(10, 2), (10, 37)]
    assert len(branches) == 0


def test_spurs_on_spurs_are_removed_over_iterations():
    # a spur (rows 4..9 at col 20) that itself carries a short spur at its top
    s = skeleton((16, 40), MAIN, ((4, 20), (9, 20)), ((4, 21), (4, 22)), ((2, 20), (3, 20)))
    _, branches = end_and_branch_points(s)
    assert len(branches) == 2  # on the main line and on the spur
    out = prune(s, 6)
    assert np.array_equal(out, skeleton((16, 40), MAIN))


def test_branch_longer_than_max_spur_is_kept():
    spur = ((1, 20), (9, 20))  # 9 px
    s = skeleton((16, 40), MAIN, spur)
    assert np.array_equal(prune(s, 6), s)
    assert np.array_equal(prune(s, 12), skeleton((16, 40), MAIN))


def test_end_point_next_to_branch_point_is_removed():
    # a one-pixel bump above the line: an end point inside the 3x3 of a branch point
    s = skeleton((16, 40), MAIN, ((9, 20), (9, 20)))
    ends, branches = end_and_branch_points(s)
    assert (9, 20) in points(ends) and points(branches) == [(10, 20)]
    assert np.array_equal(prune(s, 3), skeleton((16, 40), MAIN))


def test_crossing_of_long_fibers_is_untouched():
    s = skeleton((41, 41), ((20, 2), (20, 38)), ((2, 20), (38, 20)))
    assert np.array_equal(prune(s, 10), s)


def test_staircase_pixels_with_three_neighbours_are_not_branch_points():
    # a Guo-Hall staircase: some pixels have three neighbours, none is a junction
    s = np.zeros((12, 14), bool)
    for r, c in [(2, 1), (2, 2), (3, 3), (3, 4), (4, 4), (5, 5), (5, 6), (6, 7), (7, 7), (8, 8)]:
        s[r, c] = True
    assert max(np.sum(s[r - 1 : r + 2, c - 1 : c + 2]) - 1 for r, c in zip(*np.nonzero(s))) == 3
    ends, branches = end_and_branch_points(s)
    assert len(branches) == 0
    assert points(ends) == [(2, 1), (8, 8)]
    assert np.array_equal(prune(s, 5), s)


def test_zero_or_one_removes_nothing_and_input_is_kept():
    s = skeleton((16, 40), MAIN, ((8, 20), (9, 20)))
    before = s.copy()
    assert np.array_equal(prune(s, 0), s)
    assert np.array_equal(prune(s, 1), s)
    assert np.array_equal(s, before)


def test_rejects_bad_arguments():
    with pytest.raises(BadInputError):
        prune(np.zeros((2, 2, 2), bool), 3)
    with pytest.raises(BadInputError, match="max_spur_px"):
        prune(np.zeros((4, 4), bool), -1)


def test_a_short_separate_curve_is_not_a_spur_whatever_else_is_in_the_image():
    alone = skeleton((16, 40), ((3, 30), (3, 32)))
    with_junction = skeleton((16, 40), MAIN, ((6, 20), (9, 20)), ((3, 30), (3, 32)))
    assert np.array_equal(prune(alone, 6), alone)
    assert prune(with_junction, 6)[3, 30:33].all()
