"""Dense, ordered curve correspondence under the epipolar constraint (the
issue's "beyond the thesis" method).

The two ordered paths (same fiber, corresponding ends first) are resampled
to about one point per pixel and aligned by a monotone dynamic-programming
match (:mod:`._match_kernel`): each view-1 point is paired with view-2
points near its epipolar line, in order, with an arc-length prior where the
curve runs along the epipolar direction.  Each view-1 point's partner is
then refined to where its epipolar line crosses the view-2 path near the
matched point (sub-pixel), unless the path runs within ``ambiguous_deg`` of
the epipolar direction there: then the match stays as the prior put it and
the point is flagged ambiguous (its uncertainty says so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.stereo._match_kernel import monotone_match
from fibrobot_core.stereo.curves import arc_length, resample, smooth
from fibrobot_core.stereo.epipolar import fundamental_matrix


@dataclass(frozen=True)
class CurveMatch:
    uv1: np.ndarray  # (M, 2) view-1 points
    uv2: np.ndarray  # (M, 2) their partners in view 2
    epipolar_px: np.ndarray  # (M,) each partner's distance from the epipolar line before refinement
    ambiguous: np.ndarray  # (M,) bool: the view-2 path runs along the epipolar line there
    sin_angle: np.ndarray  # (M,) sine of the angle between the view-2 path and the epipolar line
    cost: float  # the match's total cost (px^2 per point)
    matched_share: tuple[float, float]  # of each path's length, the part the match covers


def match_epipolar(P1, P2, path1_px, path2_px, *, step_px: float = 1.0, cap_px: float = 6.0,
                   prior_weight: float = 20.0, step_penalty: float = 0.05, skip_cost: float = 2.0,
                   ambiguous_deg: float = 12.0, smooth_px: float = 1.5) -> CurveMatch:
    F = fundamental_matrix(P1, P2)
    p1 = smooth(resample(path1_px, step_px), smooth_px / step_px)
    p2 = smooth(resample(path2_px, step_px), smooth_px / step_px)
    s1, s2 = arc_length(p1), arc_length(p2)
    pairs, total = monotone_match(F, p1, p2, s1 / max(s1[-1], 1e-9), s2 / max(s2[-1], 1e-9),
                                  cap_px ** 2, prior_weight, step_penalty, skip_cost)
    # one partner per matched view-1 point: the mean matched index (a run of view-2 points where view 2 is longer)
    j_sum = np.zeros(len(p1))
    counts = np.zeros(len(p1))
    np.add.at(j_sum, pairs[:, 0], pairs[:, 1])
    np.add.at(counts, pairs[:, 0], 1)
    matched = counts > 0
    share1 = (s1[pairs[-1, 0]] - s1[pairs[0, 0]]) / max(s1[-1], 1e-9)
    share2 = (s2[pairs[-1, 1]] - s2[pairs[0, 1]]) / max(s2[-1], 1e-9)
    p1 = p1[matched]
    j_of_i = j_sum[matched] / counts[matched]
    uv2 = np.column_stack([np.interp(j_of_i, np.arange(len(p2)), p2[:, 0]),
                           np.interp(j_of_i, np.arange(len(p2)), p2[:, 1])])
    tangent2 = np.gradient(p2, axis=0)
    tangent2 /= np.linalg.norm(tangent2, axis=1, keepdims=True) + 1e-12
    h1 = np.column_stack([p1, np.ones(len(p1))])
    lines = h1 @ F.T  # epipolar lines in view 2
    normals = lines[:, :2] / (np.hypot(lines[:, 0], lines[:, 1])[:, None] + 1e-300)
    jn = np.clip(np.round(j_of_i).astype(int), 0, len(p2) - 1)
    t = tangent2[jn]
    sin_angle = np.abs(np.sum(t * normals, axis=1))  # path direction against the line's normal
    ambiguous = sin_angle < np.sin(np.radians(ambiguous_deg))
    # refine: slide along the view-2 path (locally straight) to the epipolar line
    dist = np.sum(np.column_stack([uv2, np.ones(len(uv2))]) * lines, axis=1) / np.hypot(lines[:, 0], lines[:, 1])
    slide = -dist / np.where(ambiguous, 1.0, np.sum(t * normals, axis=1))
    slide = np.clip(slide, -3.0 * step_px, 3.0 * step_px)
    refined = uv2 + np.where(ambiguous[:, None], 0.0, slide[:, None] * t)
    return CurveMatch(uv1=p1, uv2=refined, epipolar_px=np.abs(dist), ambiguous=ambiguous, sin_angle=sin_angle,
                      cost=float(total / len(pairs)), matched_share=(float(share1), float(share2)))
