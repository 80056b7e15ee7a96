"""Compiled kernels of the sub-pixel measures (:mod:`fibrobot_core.vision.centerline`):
grey levels of the mean-filtered frame at sub-pixel points, read straight
from the frame (no filtered copy is made), the ridge and background of each
cross-section, and the walk from the ridge to the edge.

Coordinates are (x, y) = (u, v) = (column, row), pixel centres at integers;
points outside the frame read the nearest edge pixel.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def sample(img, x, y, side):
    """The grey level at (x, y) of the frame filtered by a ``side`` x ``side``
    mean (odd; 1: none), bilinearly interpolated: the mean's weights and the
    interpolation's merge into (side + 1) x (side + 1) weights."""
    h, w = img.shape
    r = side // 2
    x0 = int(np.floor(x))
    y0 = int(np.floor(y))
    fx = x - x0
    fy = y - y0
    if side == 3 and 1 <= x0 < w - 2 and 1 <= y0 < h - 2:
        return _sample3(img, x0, y0, fx, fy)
    total = 0.0
    inv = 1.0 / side
    for j in range(side + 1):
        if j == 0:
            wy = (1.0 - fy) * inv
        elif j == side:
            wy = fy * inv
        else:
            wy = inv
        if wy == 0.0:
            continue
        yy = min(max(y0 - r + j, 0), h - 1)
        row = 0.0
        for i in range(side + 1):
            if i == 0:
                wx = (1.0 - fx) * inv
            elif i == side:
                wx = fx * inv
            else:
                wx = inv
            if wx == 0.0:
                continue
            xx = min(max(x0 - r + i, 0), w - 1)
            row += wx * img[yy, xx]
        total += wy * row
    return total


@njit(cache=True, nogil=True, inline="always")
def _sample3(img, x0, y0, fx, fy):
    """:func:`sample` for the 3 x 3 mean away from the frame's edge (the
    common case, unrolled)."""
    a = 1.0 - fx
    rows = 0.0
    for j in range(4):
        yy = y0 - 1 + j
        row = a * img[yy, x0 - 1] + img[yy, x0] + img[yy, x0 + 1] + fx * img[yy, x0 + 2]
        if j == 0:
            rows += (1.0 - fy) * row
        elif j == 3:
            rows += fy * row
        else:
            rows += row
    return rows / 9.0


@njit(cache=True, nogil=True)
def ridges_and_backgrounds(img, centres, normals, inner_px, outer_px, step, n_outside, side):
    """Per cross-section (centre, unit normal): the offset and grey level of
    the brightest point within ``inner_px`` of the centre, and the background:
    the lower of the medians of ``n_outside`` points at the two ends of the
    section (``outer_px`` from the centre, inwards by ``step``)."""
    n = len(centres)
    peak_at = np.empty(n)
    peak = np.empty(n)
    background = np.empty(n)
    m = int(np.floor(inner_px / step))
    side_a = np.empty(n_outside)
    side_b = np.empty(n_outside)
    for s in range(n):
        cu, cv = centres[s, 0], centres[s, 1]
        nu, nv = normals[s, 0], normals[s, 1]
        best = -np.inf
        best_o = 0.0
        for k in range(-m, m + 1):
            o = k * step
            g = sample(img, cu + nu * o, cv + nv * o, side)
            if g > best:
                best = g
                best_o = o
        for k in range(n_outside):
            o = outer_px - k * step
            side_a[k] = sample(img, cu + nu * o, cv + nv * o, side)
            side_b[k] = sample(img, cu - nu * o, cv - nv * o, side)
        peak_at[s] = best_o
        peak[s] = best
        background[s] = min(_median_in_place(side_a), _median_in_place(side_b))
    return peak_at, peak, background


@njit(cache=True, nogil=True)
def _median_in_place(a):
    """Median of a few values (insertion sort in place: no allocation)."""
    n = len(a)
    for i in range(1, n):
        x = a[i]
        j = i - 1
        while j >= 0 and a[j] > x:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = x
    return a[n // 2] if n % 2 else 0.5 * (a[n // 2 - 1] + a[n // 2])


@njit(cache=True, nogil=True)
def _running_median5(x):
    """Median of each value and its two neighbours each side (fewer at the ends)."""
    n = len(x)
    out = np.empty(n)
    window = np.empty(5)
    for i in range(n):
        lo = max(0, i - 2)
        hi = min(n, i + 3)
        for k in range(lo, hi):
            window[k - lo] = x[k]
        out[i] = _median_in_place(window[:hi - lo])
    return out


@njit(cache=True, nogil=True)
def cross_sections(img, centres, normals, inner_px, outer_px, step, n_outside, side, edge_level, min_contrast,
                   edge_hint):
    """The two edges of each cross-section (centre, unit normal): offsets
    along the normal (left < 0 < right, NaN where an edge is not found or the
    fiber does not stand out from the background by ``min_contrast``) and
    the edge level used.  The ridge and background (see
    :func:`ridges_and_backgrounds`) are smoothed by a running median of five
    sections: they change slowly along a fiber, noise does not.  Each walk to
    an edge starts at ``edge_hint`` from the centre when that point is still
    above the level (a shortcut across a wide fiber), else at the ridge."""
    peak_at, peak, background = ridges_and_backgrounds(img, centres, normals, inner_px, outer_px, step,
                                                       n_outside, side)
    peak = _running_median5(peak)
    background = _running_median5(background)
    n = len(centres)
    level = background + edge_level * (peak - background)
    left = np.full(n, np.nan)
    right = np.full(n, np.nan)
    one = np.empty((1, 2))
    one_dir = np.empty((1, 2))
    start = np.empty(1)
    lv = np.empty(1)
    for s in range(n):
        if peak[s] - background[s] < min_contrast:
            continue
        cu, cv = centres[s, 0], centres[s, 1]
        one[0, 0], one[0, 1] = cu, cv
        lv[0] = level[s]
        for sign in (1.0, -1.0):
            du, dv = sign * normals[s, 0], sign * normals[s, 1]
            one_dir[0, 0], one_dir[0, 1] = du, dv
            o = sign * peak_at[s]
            if edge_hint > o and sample(img, cu + du * edge_hint, cv + dv * edge_hint, side) >= level[s]:
                o = edge_hint
            start[0] = o
            found = walk_to_level(img, one, one_dir, start, lv, outer_px, step, side)[0]
            if sign > 0:
                right[s] = found
            else:
                left[s] = -found
    return left, right, level


@njit(cache=True, nogil=True)
def walk_to_level(img, centres, directions, start, level, limit, step, side):
    """Per point, from ``start`` along ``directions`` (offsets from the
    centre), the offset where the grey level first falls below ``level``,
    linearly interpolated between the two samples around it; NaN when it does
    not within ``limit``."""
    n = len(centres)
    out = np.full(n, np.nan)
    for s in range(n):
        cu, cv = centres[s, 0], centres[s, 1]
        du, dv = directions[s, 0], directions[s, 1]
        o = start[s]
        before = sample(img, cu + du * o, cv + dv * o, side)
        lv = level[s]
        while o < limit:
            o_next = o + step
            g = sample(img, cu + du * o_next, cv + dv * o_next, side)
            if g < lv:
                frac = (before - lv) / (before - g) if before > g else 0.0
                out[s] = o + min(max(frac, 0.0), 1.0) * step
                break
            before = g
            o = o_next
    return out
