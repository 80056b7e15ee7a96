"""Compiled kernels of the grasp decisions (see fibrobot_core.grasp.wet)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _unit(x, y):
    n = np.sqrt(x * x + y * y)
    if n < 1e-12:
        return 0.0, 0.0
    return x / n, y / n


@njit(cache=True, nogil=True)
def pair_cosines(b, a, c, e, d, f, start, end):
    """For every pair (B_i, E_j): the cosine of the straightness angle and of
    the fold angle (both: the largest cosine of the angles that must be large).

    b, a, c: (nb, 2) grasp point B and its outer and inner section ends;
    e, d, f: (ne, 2) E with its inner and outer section ends; start, end: (2,)
    the fiber's ends.  Returns two (nb, ne) arrays.
    """
    nb = b.shape[0]
    ne = e.shape[0]
    straight = np.empty((nb, ne))
    fold = np.empty((nb, ne))
    ba = np.empty((nb, 2))
    bc = np.empty((nb, 2))
    bs = np.empty((nb, 2))
    for i in range(nb):
        ba[i, 0], ba[i, 1] = _unit(a[i, 0] - b[i, 0], a[i, 1] - b[i, 1])
        bc[i, 0], bc[i, 1] = _unit(c[i, 0] - b[i, 0], c[i, 1] - b[i, 1])
        bs[i, 0], bs[i, 1] = _unit(start[0] - b[i, 0], start[1] - b[i, 1])
    ef = np.empty((ne, 2))
    ed = np.empty((ne, 2))
    ee = np.empty((ne, 2))
    for j in range(ne):
        ef[j, 0], ef[j, 1] = _unit(f[j, 0] - e[j, 0], f[j, 1] - e[j, 1])
        ed[j, 0], ed[j, 1] = _unit(d[j, 0] - e[j, 0], d[j, 1] - e[j, 1])
        ee[j, 0], ee[j, 1] = _unit(end[0] - e[j, 0], end[1] - e[j, 1])
    for i in range(nb):
        for j in range(ne):
            ux, uy = _unit(e[j, 0] - b[i, 0], e[j, 1] - b[i, 1])  # B -> E; E -> B is its negative
            s = ux * ba[i, 0] + uy * ba[i, 1]  # cos angle(BE, BA)
            s = max(s, -(ux * bc[i, 0] + uy * bc[i, 1]))  # cos(180 - angle(BE, BC))
            s = max(s, -(ux * ef[j, 0] + uy * ef[j, 1]))  # cos angle(EB, EF)
            s = max(s, ux * ed[j, 0] + uy * ed[j, 1])  # cos(180 - angle(EB, ED))
            straight[i, j] = s
            fold[i, j] = max(ux * bs[i, 0] + uy * bs[i, 1], -(ux * ee[j, 0] + uy * ee[j, 1]))
    return straight, fold
