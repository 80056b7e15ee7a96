"""Epipolar geometry of a calibrated camera pair (Hartley & Zisserman 9.2).

A point u1 in view 1 lies, in view 2, on the line l2 = F u1; the distance
of a view-2 point from that line is what the dense curve match minimizes.
"""

from __future__ import annotations

import numpy as np


def camera_centre(P: np.ndarray) -> np.ndarray:
    """The homogeneous centre C (4,) with P C = 0 (a point at infinity for
    an affine camera)."""
    _, _, vt = np.linalg.svd(np.asarray(P, dtype=np.float64))
    return vt[-1]


def fundamental_matrix(P1: np.ndarray, P2: np.ndarray) -> np.ndarray:
    """F with u2^T F u1 = 0, from the two camera matrices: F = [e2]x P2 P1^+."""
    P1 = np.asarray(P1, dtype=np.float64)
    P2 = np.asarray(P2, dtype=np.float64)
    e2 = P2 @ camera_centre(P1)
    ex = np.array([[0.0, -e2[2], e2[1]], [e2[2], 0.0, -e2[0]], [-e2[1], e2[0], 0.0]])
    F = ex @ P2 @ np.linalg.pinv(P1)
    return F / np.linalg.norm(F)


def epipolar_distances(F: np.ndarray, pts1: np.ndarray, pts2: np.ndarray) -> np.ndarray:
    """(N1, N2) symmetric epipolar distance (px): for each pair, the mean of
    the view-2 point's distance from the line of the view-1 point and vice
    versa."""
    h1 = np.column_stack([pts1, np.ones(len(pts1))])
    h2 = np.column_stack([pts2, np.ones(len(pts2))])
    l2 = h1 @ F.T  # lines in view 2, (N1, 3)
    l1 = h2 @ F  # lines in view 1, (N2, 3)
    n2 = np.hypot(l2[:, 0], l2[:, 1])[:, None]
    n1 = np.hypot(l1[:, 0], l1[:, 1])[None, :]
    alg = l2 @ h2.T  # u2^T F u1 for each pair: (N1, N2)
    return 0.5 * np.abs(alg) * (1.0 / n2 + 1.0 / n1)
