"""Length and width of a fiber measured on its grey levels (SPEC 3.4): a
sub-pixel centerline from the fiber's edges, smoothed, from tip to tip.

Counting the skeleton's pixel steps (1 and √2) over-estimates a fiber's
length by up to 8 % at 22.5° (about 3 % on average) and stops half a width
short of each tip; the distance transform gives the width to half a pixel.
Here the fiber is cut across at evenly spaced *stations* along its pixel
path: on each cross-section (grey levels interpolated every quarter pixel)
the two edges are where the grey level falls to ``edge_level`` between the
background beside the fiber and the ridge's brightness (0.5: the half
maximum, the true edge of a blurred fiber wider than the blur), found to a
fraction of a pixel by linear interpolation.  The edges' midpoints are the
centerline, smoothed along the fiber; the edges' distance is the width.
Each end is continued along the centerline's direction to where the grey
level falls to the same level: the tip of the fiber's rounded end.  The
length is the centerline's arc length from tip to tip, so it includes the
rounded ends (a straight fiber's length is its centerline's plus one width).

Everything is vectorised over the stations (one ``cv2.remap`` per fiber for
the cross-sections): a few milliseconds for the fibers of a full frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d

SAMPLE_STEP_PX = 0.25  # along a cross-section
OUTSIDE_PX = 1.5  # the background is read on the outermost 1.5 px of each side
MIN_CONTRAST = 3.0  # grey levels (of the frame's scale) between ridge and background, at the least
MIN_STATIONS = 3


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


class _Crop:
    """The frame around a fiber as float32, smoothed, sampled in frame coordinates."""

    def __init__(self, grey: np.ndarray, points: np.ndarray, margin: float, denoise_px: int):
        h, w = grey.shape
        self.u0 = max(0, int(np.floor(points[:, 0].min() - margin)))
        self.v0 = max(0, int(np.floor(points[:, 1].min() - margin)))
        u1 = min(w, int(np.ceil(points[:, 0].max() + margin)) + 1)
        v1 = min(h, int(np.ceil(points[:, 1].max() + margin)) + 1)
        crop = np.asarray(grey[self.v0:v1, self.u0:u1], dtype=np.float32)
        self.image = cv2.blur(crop, (denoise_px, denoise_px)) if denoise_px > 1 else crop

    def sample(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bilinear grey levels at (u, v) (same shapes; fewer than 32767 rows)."""
        return cv2.remap(self.image, (u - self.u0).astype(np.float32), (v - self.v0).astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _first_below(values: np.ndarray, level: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of ``values``, the sub-pixel index past ``start`` where the
    values first fall below ``level`` (linear interpolation), and whether
    they do."""
    k = values.shape[1]
    idx = np.arange(k)
    below = (values < level[:, None]) & (idx[None, :] > start[:, None])
    found = below.any(axis=1)
    j = np.where(found, np.argmax(below, axis=1), 1)
    j = np.maximum(j, 1)
    rows = np.arange(len(values))
    before, after = values[rows, j - 1], values[rows, j]
    frac = np.clip((before - level) / np.maximum(before - after, 1e-6), 0.0, 1.0)
    return j - 1 + frac, found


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
) -> FiberMeasure | None:
    """Measure one fiber on ``grey`` (the frame, any numeric dtype) along its
    pixel path ``path_uv`` ((N, 2) (u, v), end to end).

    ``width_guess_px``: the width from the mask (sets how far the smoothing of
    the path and the tips' search reach); ``max_width_px``: the widest fiber
    (the cross-sections reach half of it and a few pixels beyond);
    ``spacing_px``: between stations; ``smoothing_px``: the centerline's
    moving average; ``edge_level``: the edge's share between background and
    ridge; ``denoise_px``: the mean filter applied to the crop first.
    Returns None when fewer than three cross-sections find both edges (the
    caller keeps the count of steps).
    """
    pts = np.asarray(path_uv, dtype=np.float64)
    if len(pts) < 3:
        return None
    guess = max(1.0, float(width_guess_px))
    half = 0.5 * max(float(max_width_px), 1.5 * guess) + 4.0
    crop = _Crop(grey, pts, half + guess + 4.0, denoise_px)

    # stations evenly spaced along the smoothed pixel path
    path = smooth_polyline(pts, _odd(max(5.0, guess)))
    s = _arc(path)
    if s[-1] <= 0:
        return None
    n = max(MIN_STATIONS, int(np.ceil(s[-1] / spacing_px)) + 1)
    at = np.linspace(0.0, s[-1], n)
    centres = np.column_stack([np.interp(at, s, path[:, 0]), np.interp(at, s, path[:, 1])])
    tangents = _directions(centres, max(1, int(round(0.5 * guess / (s[-1] / (n - 1))))))
    normals = np.column_stack([-tangents[:, 1], tangents[:, 0]])

    offsets = np.arange(-half, half + 1e-9, SAMPLE_STEP_PX)
    k = len(offsets)
    values = crop.sample(centres[:, 0, None] + normals[:, 0, None] * offsets,
                         centres[:, 1, None] + normals[:, 1, None] * offsets)
    inner = np.abs(offsets) <= max(1.0, 0.5 * guess)
    inner_idx = np.flatnonzero(inner)
    peak_at = inner_idx[np.argmax(values[:, inner], axis=1)]
    n_out = max(1, int(round(OUTSIDE_PX / SAMPLE_STEP_PX)))
    background = np.minimum(np.median(values[:, :n_out], axis=1), np.median(values[:, -n_out:], axis=1))
    peak = values[np.arange(n), peak_at]
    # the ridge and the background change slowly along a fiber; noise does not
    size = min(n, 5)
    background = median_filter(background, size=size, mode="nearest")
    peak = median_filter(peak, size=size, mode="nearest")
    level = background + edge_level * (peak - background)

    right, found_r = _first_below(values, level, peak_at)
    left_rev, found_l = _first_below(values[:, ::-1], level, k - 1 - peak_at)
    left = k - 1 - left_rev
    ok = found_r & found_l & (peak - background >= MIN_CONTRAST)
    if np.count_nonzero(ok) < MIN_STATIONS:
        return None
    o_right = offsets[0] + right * SAMPLE_STEP_PX
    o_left = offsets[0] + left * SAMPLE_STEP_PX
    mid = 0.5 * (o_right + o_left)
    widths = o_right - o_left
    line = (centres + normals * mid[:, None])[ok]
    line = smooth_polyline(line, _odd(smoothing_px / (s[-1] / (n - 1))))

    # the width away from the rounded ends (where a cross-section cuts the cap)
    away = ok & (at >= guess) & (at <= s[-1] - guess)
    width = float(np.median(widths[away] if away.any() else widths[ok]))

    tips = [_tip(crop, line[::-1], level[ok][::-1], guess, half), _tip(crop, line, level[ok], guess, half)]
    centerline = np.vstack([tips[0], line, tips[1]])
    return FiberMeasure(centerline_uv=centerline, length_px=float(_arc(centerline)[-1]), width_px=width,
                        n_sections=int(np.count_nonzero(ok)))


def _tip(crop: _Crop, line: np.ndarray, level: np.ndarray, guess: float, half: float) -> np.ndarray:
    """Where the fiber ends beyond ``line[-1]``: along the direction of the
    line's last width, the first point whose grey level is below the level of
    the last cross-sections."""
    end = line[-1]
    back = _arc(line[::-1])
    j = min(len(line) - 1, int(np.searchsorted(back, max(guess, 2.0))))
    direction = end - line[-1 - j]
    norm = float(np.hypot(*direction))
    if norm == 0:
        return end
    direction = direction / norm
    steps = np.arange(0.0, guess + half + 1e-9, SAMPLE_STEP_PX)
    values = crop.sample((end[0] + direction[0] * steps)[None, :], (end[1] + direction[1] * steps)[None, :])
    lv = np.array([float(np.median(level[-3:]))])
    where, found = _first_below(values, lv, np.zeros(1, dtype=np.int64))
    if not found[0]:
        return end
    return end + direction * where[0] * SAMPLE_STEP_PX
