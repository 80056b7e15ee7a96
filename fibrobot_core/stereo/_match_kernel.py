"""Compiled kernel of the dense curve match: a monotone dynamic-programming
alignment of two ordered 2D paths under the epipolar constraint."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def monotone_match(F, pts1, pts2, s1, s2, cap, prior_weight, step_penalty, skip_cost):
    """Index pairs (K, 2) of the cheapest monotone match of the two paths,
    and its total cost.  The match may leave out the start or the end of
    either path at ``skip_cost`` per point left out: a skeleton's end lies a
    little differently in each view, and a forced end-to-end match would pull
    the last correspondences off.

    Cell cost: min(d^2, cap) with d the symmetric epipolar distance (px),
    plus ``prior_weight`` * (s1_i - s2_j)^2 on the normalized arc lengths
    (0..1): where a section runs along the epipolar direction every match
    is equally good by the epipolar term, and the prior spreads it evenly
    instead of arbitrarily.  Steps that advance one path only add
    ``step_penalty``.
    """
    n1, n2 = pts1.shape[0], pts2.shape[0]
    # epipolar lines of view-1 points in view 2, and of view-2 points in view 1, normalized
    l2 = np.empty((n1, 3))
    for i in range(n1):
        a = F[0, 0] * pts1[i, 0] + F[0, 1] * pts1[i, 1] + F[0, 2]
        b = F[1, 0] * pts1[i, 0] + F[1, 1] * pts1[i, 1] + F[1, 2]
        c = F[2, 0] * pts1[i, 0] + F[2, 1] * pts1[i, 1] + F[2, 2]
        n = np.sqrt(a * a + b * b) + 1e-300
        l2[i, 0], l2[i, 1], l2[i, 2] = a / n, b / n, c / n
    l1 = np.empty((n2, 3))
    for j in range(n2):
        a = F[0, 0] * pts2[j, 0] + F[1, 0] * pts2[j, 1] + F[2, 0]
        b = F[0, 1] * pts2[j, 0] + F[1, 1] * pts2[j, 1] + F[2, 1]
        c = F[0, 2] * pts2[j, 0] + F[1, 2] * pts2[j, 1] + F[2, 2]
        n = np.sqrt(a * a + b * b) + 1e-300
        l1[j, 0], l1[j, 1], l1[j, 2] = a / n, b / n, c / n
    D = np.empty((n1, n2))
    move = np.zeros((n1, n2), dtype=np.int8)  # 0 diagonal, 1 from (i-1, j), 2 from (i, j-1)
    for i in range(n1):
        for j in range(n2):
            d2 = abs(l2[i, 0] * pts2[j, 0] + l2[i, 1] * pts2[j, 1] + l2[i, 2])
            d1 = abs(l1[j, 0] * pts1[i, 0] + l1[j, 1] * pts1[i, 1] + l1[j, 2])
            d = 0.5 * (d1 + d2)
            cost = min(d * d, cap) + prior_weight * (s1[i] - s2[j]) ** 2
            best = np.inf
            m = 3  # start here
            if i == 0 or j == 0:
                best = (i + j) * skip_cost
            if i > 0 and j > 0 and D[i - 1, j - 1] < best:
                best = D[i - 1, j - 1]
                m = 0
            if i > 0 and D[i - 1, j] + step_penalty < best:
                best = D[i - 1, j] + step_penalty
                m = 1
            if j > 0 and D[i, j - 1] + step_penalty < best:
                best = D[i, j - 1] + step_penalty
                m = 2
            D[i, j] = best + cost
            move[i, j] = m
    # the best end: on the last row or the last column, paying for what is left out
    i, j = n1 - 1, n2 - 1
    total = D[i, j]
    for jj in range(n2):
        c = D[n1 - 1, jj] + (n2 - 1 - jj) * skip_cost
        if c < total:
            total, i, j = c, n1 - 1, jj
    for ii in range(n1):
        c = D[ii, n2 - 1] + (n1 - 1 - ii) * skip_cost
        if c < total:
            total, i, j = c, ii, n2 - 1
    out = np.empty((n1 + n2, 2), dtype=np.int64)
    k = 0
    while True:
        out[k, 0], out[k, 1] = i, j
        k += 1
        m = move[i, j]
        if m == 3:
            break
        if m == 0:
            i -= 1
            j -= 1
        elif m == 1:
            i -= 1
        else:
            j -= 1
    return out[:k][::-1].copy(), total
