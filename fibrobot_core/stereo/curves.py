"""Polylines: arc length, resampling, and ordering a path's direction."""

from __future__ import annotations

import numpy as np


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative length from the first point: (N,)."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])


def points_at(points: np.ndarray, s: np.ndarray, s_query: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``points`` (N, d) at arc lengths ``s_query``."""
    pts = np.asarray(points, dtype=np.float64)
    return np.column_stack([np.interp(s_query, s, pts[:, d]) for d in range(pts.shape[1])])


def resample(points: np.ndarray, max_step: float) -> np.ndarray:
    """The polyline with equally spaced points, consecutive ones at most
    ``max_step`` apart, both ends kept."""
    pts = np.asarray(points, dtype=np.float64)
    s = arc_length(pts)
    if len(pts) < 2 or s[-1] == 0:
        return pts.copy()
    # drop repeated points, which np.interp cannot place
    keep = np.concatenate([[True], np.diff(s) > 0])
    pts, s = pts[keep], s[keep]
    n = max(2, int(np.ceil(s[-1] / max_step)) + 1)
    return points_at(pts, s, np.linspace(0.0, s[-1], n))


def smooth(points: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along the polyline (``sigma`` in samples), the ends
    held: takes out the pixel staircase of a skeleton and point noise."""
    pts = np.asarray(points, dtype=np.float64)
    if sigma <= 0 or len(pts) < 3:
        return pts.copy()
    from scipy.ndimage import gaussian_filter1d

    out = gaussian_filter1d(pts, sigma, axis=0, mode="nearest")
    out[0], out[-1] = pts[0], pts[-1]
    return out
