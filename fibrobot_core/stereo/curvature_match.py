"""The thesis's curve correspondence (SPEC 6.1): curvature change points.

Along each ordered path (resampled to one point per pixel), the curvature
signal is the signed turning angle between x_{i-k} -> x_i and x_i -> x_{i+k},
smoothed by a moving window w.  Its local extrema are the change points,
each with its direction (the sign).  Mismatches are avoided by (1) dropping
change points whose curvature differs by less than ``min_change_deg`` from
the preceding or following one, in both views, and (2) cross-correlating
the two signals (on normalized arc length) to align them, then pairing each
view-1 change point with the nearest view-2 change point of the same
direction.  The pairs (and the ends) anchor the match; between anchors both
paths are resampled by arc length and paired sample by sample.
"""

from __future__ import annotations

import numpy as np

from fibrobot_core.stereo.curves import arc_length, points_at, resample


def curvature_signal(path_px: np.ndarray, k: int, w: int) -> np.ndarray:
    """Signed turning angle (degrees) at each point; 0 within k of the ends."""
    p = np.asarray(path_px, dtype=np.float64)
    n = len(p)
    out = np.zeros(n)
    if n <= 2 * k:
        return out
    a = p[k:n - k] - p[:n - 2 * k]
    b = p[2 * k:] - p[k:n - k]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    out[k:n - k] = np.degrees(np.arctan2(cross, np.sum(a * b, axis=1)))
    if w > 1:
        out = np.convolve(out, np.ones(w) / w, mode="same")
    return out


def change_points(signal: np.ndarray, min_abs_deg: float, min_change_deg: float) -> np.ndarray:
    """Indices of the curvature extrema that matter."""
    c = signal
    idx = [i for i in range(1, len(c) - 1)
           if abs(c[i]) >= min_abs_deg and abs(c[i]) >= abs(c[i - 1]) and abs(c[i]) > abs(c[i + 1])]
    keep = []
    for n, i in enumerate(idx):
        prev_ok = n == 0 or abs(c[i] - c[idx[n - 1]]) >= min_change_deg
        next_ok = n == len(idx) - 1 or abs(c[i] - c[idx[n + 1]]) >= min_change_deg
        if prev_ok and next_ok:
            keep.append(i)
    return np.array(keep, dtype=int)


def match_curvature(path1_px, path2_px, *, k_px: int, w_px: int, min_abs_deg: float = 3.0,
                    min_change_deg: float = 3.0, max_shift: float = 0.1, pair_tolerance: float = 0.05,
                    step_px: float = 1.0) -> tuple[np.ndarray, np.ndarray, int]:
    """(uv1, uv2, number of change-point pairs): corresponding samples of
    the two paths, anchored at the paired change points and the ends."""
    p1, p2 = resample(path1_px, step_px), resample(path2_px, step_px)
    s1, s2 = arc_length(p1), arc_length(p2)
    c1 = curvature_signal(p1, k_px, w_px)
    c2 = curvature_signal(p2, k_px, w_px)
    cp1 = change_points(c1, min_abs_deg, min_change_deg)
    cp2 = change_points(c2, min_abs_deg, min_change_deg)
    # align the signals on normalized arc length by cross-correlation
    grid = np.linspace(0.0, 1.0, 512)
    g1 = np.interp(grid, s1 / s1[-1], c1)
    g2 = np.interp(grid, s2 / s2[-1], c2)
    shifts = np.arange(-int(max_shift * 512), int(max_shift * 512) + 1)
    scores = [np.dot(g1[max(0, -d):512 - max(0, d)], g2[max(0, d):512 - max(0, -d)]) for d in shifts]
    shift = shifts[int(np.argmax(scores))] / 511.0
    anchors = [(0.0, 0.0)]
    t1, t2 = s1[cp1] / s1[-1], s2[cp2] / s2[-1]
    for i, t in zip(cp1, t1):
        same = [(abs(t + shift - u), j) for j, u in zip(cp2, t2) if np.sign(c2[j]) == np.sign(c1[i])]
        if not same:
            continue
        gap, j = min(same)
        if gap <= pair_tolerance and s1[i] > anchors[-1][0] and s2[j] > anchors[-1][1]:
            anchors.append((s1[i], s2[j]))
    n_pairs = len(anchors) - 1
    anchors.append((s1[-1], s2[-1]))
    uv1, uv2 = [], []
    for (a1, a2), (b1, b2) in zip(anchors[:-1], anchors[1:]):
        n = max(2, int(np.ceil(max(b1 - a1, b2 - a2) / step_px)) + 1)
        q1 = np.linspace(a1, b1, n)[:-1]
        q2 = np.linspace(a2, b2, n)[:-1]
        uv1.append(points_at(p1, s1, q1))
        uv2.append(points_at(p2, s2, q2))
    uv1.append(p1[-1:])
    uv2.append(p2[-1:])
    return np.vstack(uv1), np.vstack(uv2), n_pairs
