"""Length and width of a fiber measured on its grey levels (SPEC 3.4): a
sub-pixel centerline from the fiber's edges, smoothed, from tip to tip.

Counting the skeleton's pixel steps (1 and √2) over-estimates a fiber's
length by up to 8 % at 22.5° (about 3 % on average) and stops half a width
short of each tip; the distance transform gives the width to half a pixel.
Here the fiber is cut across at evenly spaced *stations* along its pixel
path: on each cross-section (grey levels interpolated every half pixel)
the two edges are where the grey level falls to ``edge_level`` between the
background beside the fiber and the ridge's brightness (0.5: the half
maximum, the true edge of a blurred fiber wider than the blur), found to a
fraction of a pixel by linear interpolation.  The edges' midpoints are the
centerline, smoothed along the fiber; the edges' distance is the width.
Each end is continued along the centerline's direction to where the grey
level falls to the same level: the tip of the fiber's rounded end.  The
length is the centerline's arc length from tip to tip, so it includes the
rounded ends (a straight fiber's length is its centerline's plus one width).

The grey levels are those of the frame under the segmentation's mean filter
(against noise), read at sub-pixel points by compiled kernels
(:mod:`fibrobot_core.vision._centerline_kernels`) straight from the frame:
a few milliseconds for the fibers of a full frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from fibrobot_core.vision._centerline_kernels import cross_sections, walk_to_level

SAMPLE_STEP_PX = 0.5  # along a cross-section (the blur makes the edge smooth over a pixel: linear between samples)
OUTSIDE_PX = 1.5  # the background is read on the outermost 1.5 px of each side
MIN_CONTRAST = 3.0  # grey levels (8-bit) between ridge and background, at the least
MIN_STATIONS = 3
RIDGE_SEARCH_PX = 1.5  # the ridge is looked for this far either side of the skeleton


@dataclass
class FiberMeasure:
    """A fiber's sub-pixel measures, in pixels of the frame: ``centerline_uv``
    (K, 2) (u, v) from tip to tip (the first and last points are the tips),
    ``length_px`` its arc length, ``width_px`` the median distance of the
    edges (None when no cross-section found both), ``n_sections`` the
    cross-sections that did."""

    centerline_uv: np.ndarray
    length_px: float
    width_px: float | None
    n_sections: int

    @property
    def curl(self) -> float | None:
        """Arc length over the tips' distance."""
        chord = float(np.hypot(*(self.centerline_uv[-1] - self.centerline_uv[0])))
        return self.length_px / chord if chord > 0 else None


def _odd(n: float) -> int:
    return max(1, int(round(n)) | 1)


def _arc(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def smooth_polyline(points: np.ndarray, window: int) -> np.ndarray:
    """Moving average of ``window`` points with the ends extended by point
    reflection (2·p0 − p_k), so that a straight line stays where it is, ends
    included, and the smoothing does not shorten the curve."""
    k = window // 2
    if k < 1 or len(points) < 3:
        return points
    k = min(k, len(points) - 1)
    head = 2 * points[0] - points[1:k + 1][::-1]
    tail = 2 * points[-1] - points[-k - 1:-1][::-1]
    padded = np.vstack([head, points, tail])
    return uniform_filter1d(padded, size=2 * k + 1, axis=0, mode="nearest")[k:-k]


def _directions(points: np.ndarray, reach: int) -> np.ndarray:
    """Unit tangents by central differences over ``reach`` points each side."""
    n = len(points)
    idx = np.arange(n)
    d = points[np.minimum(idx + reach, n - 1)] - points[np.maximum(idx - reach, 0)]
    return d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]


def measure_fiber(
    grey: np.ndarray,
    path_uv: np.ndarray,
    *,
    width_guess_px: float,
    max_width_px: float,
    spacing_px: float,
    smoothing_px: float,
    edge_level: float,
    denoise_px: int = 3,
    min_contrast: float = MIN_CONTRAST,
) -> FiberMeasure | None:
    """Measure one fiber on ``grey`` (the frame, any numeric dtype) along its
    pixel path ``path_uv`` ((N, 2) (u, v), end to end).

    ``width_guess_px``: the width from the mask (sets how far the smoothing of
    the path and the tips' search reach); ``max_width_px``: the widest fiber
    (the cross-sections reach half of it and a few pixels beyond);
    ``spacing_px``: between stations; ``smoothing_px``: the centerline's
    moving average; ``edge_level``: the edge's share between background and
    ridge; ``denoise_px``: the side of the mean filter the grey levels are
    read through; ``min_contrast``: how far the ridge must stand above the background (in
    the frame's grey levels) for a cross-section to count.
    Returns None when fewer than three cross-sections find both edges (the
    caller keeps the count of steps).
    """
    pts = np.asarray(path_uv, dtype=np.float64)
    if len(pts) < 3:
        return None
    guess = max(1.0, float(width_guess_px))
    half = 0.5 * max(float(max_width_px), 1.5 * guess) + 4.0
    side = max(1, int(denoise_px)) | 1
    img = np.ascontiguousarray(grey)

    # stations evenly spaced along the smoothed pixel path
    path = smooth_polyline(pts, _odd(max(5.0, guess)))
    s = _arc(path)
    if s[-1] <= 0:
        return None
    n = max(MIN_STATIONS, int(np.ceil(s[-1] / spacing_px)) + 1)
    at = np.linspace(0.0, s[-1], n)
    spacing = s[-1] / (n - 1)
    centres = np.column_stack([np.interp(at, s, path[:, 0]), np.interp(at, s, path[:, 1])])
    tangents = _directions(centres, max(1, int(round(0.5 * guess / spacing))))
    normals = np.column_stack([-tangents[:, 1], tangents[:, 0]])

    n_out = max(1, int(round(OUTSIDE_PX / SAMPLE_STEP_PX)))
    # the skeleton runs within a pixel or so of the fiber's middle: the ridge is near it
    o_left, o_right, level = cross_sections(img, centres, normals, RIDGE_SEARCH_PX, half, SAMPLE_STEP_PX, n_out,
                                            side, float(edge_level), float(min_contrast), max(0.0, 0.5 * guess - 2.0))
    mid = 0.5 * (o_right + o_left)
    widths = o_right - o_left
    # a section whose edges are far from the mask's (a neighbour close enough
    # to merge with the fiber at the edge level) is left out, not followed
    ok = np.isfinite(widths) & (widths <= 1.3 * guess + 1.5) & (np.abs(mid) <= 0.15 * guess + 1.5)
    if np.count_nonzero(ok) < MIN_STATIONS:
        return None
    line = (centres + normals * mid[:, None])[ok]
    line = smooth_polyline(line, _odd(smoothing_px / spacing))

    # the width away from the rounded ends (where a cross-section cuts the cap)
    away = ok & (at >= guess) & (at <= s[-1] - guess)
    width = float(np.median(widths[away] if away.any() else widths[ok]))

    tips = _tips(img, line, level[ok], pts[[0, -1]], spacing, guess, half, side)
    centerline = np.vstack([tips[:1], line, tips[1:]])
    return FiberMeasure(centerline_uv=centerline, length_px=float(_arc(centerline)[-1]), width_px=width,
                        n_sections=int(np.count_nonzero(ok)))


def _tips(img: np.ndarray, line: np.ndarray, level: np.ndarray, path_ends: np.ndarray, spacing: float,
          guess: float, half: float, side: int) -> np.ndarray:
    """Where the fiber ends beyond each end of ``line``: along the direction
    of the line's last width, the first point whose grey level is below the
    level of the end's last cross-sections, looked for from the pixel path's
    end on (which lies inside the fiber: a dim neck before it is not its
    tip).  (2, 2): before the first point, after the last."""
    ends = line[[0, -1]]
    reach = max(guess, 2.0)
    directions = np.empty((2, 2))
    levels = np.empty(2)
    for k, part in enumerate((line[: len(line) // 2 + 1][::-1], line[len(line) // 2:])):
        tail = part[-min(len(part), int(np.ceil(reach / spacing)) + 2):]  # a width's worth of points
        back = _arc(tail[::-1])
        j = min(len(tail) - 1, int(np.searchsorted(back, reach)))
        d = tail[-1] - tail[-1 - j]
        directions[k] = d / max(float(np.hypot(*d)), 1e-12)
        levels[k] = float(np.median(level[:3] if k == 0 else level[-3:]))
    start = np.maximum(0.0, np.einsum("ij,ij->i", path_ends - ends, directions))
    where = walk_to_level(img, ends, directions, start, levels, float(start.max()) + guess + half, SAMPLE_STEP_PX,
                          side)
    return ends + directions * np.where(np.isfinite(where), where, 0.0)[:, None]
