"""Compiled Guo-Hall thinning on a worklist of boundary pixels.

Pixel-identical to ``skimage.morphology.thin``: the same two sub-iterations in
the same order, every decision of a sub-iteration taken on the image as it was
when that sub-iteration started.  Only pixels whose deletion is still possible
are visited: a pixel joins the worklist when a neighbour is deleted and leaves
it once it has survived one sub-iteration of each kind with an unchanged
neighbourhood (an interior pixel, code 255, is never deletable).  The work is
thus proportional to the pixels removed, not to image size x iterations.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def nonzero_indices(flat):
    """Indices of the non-zero bytes of a 1D uint8 array, skipping zero
    8-byte words (most of a frame is background)."""
    n = flat.size
    n_words = n // 8
    words = flat[: n_words * 8].view(np.uint64)
    count = 0
    for i in range(n_words):
        if words[i]:
            for j in range(8 * i, 8 * i + 8):
                if flat[j]:
                    count += 1
    for j in range(n_words * 8, n):
        if flat[j]:
            count += 1
    out = np.empty(count, dtype=np.int64)
    count = 0
    for i in range(n_words):
        if words[i]:
            for j in range(8 * i, 8 * i + 8):
                if flat[j]:
                    out[count] = j
                    count += 1
    for j in range(n_words * 8, n):
        if flat[j]:
            out[count] = j
            count += 1
    return out


@njit(cache=True, nogil=True)
def thin_padded(img, lut_odd, lut_even):
    """Thin ``img`` in place.

    ``img``: C-contiguous 2D uint8 array of 0/1 whose first and last rows and
    columns are 0 (a one-pixel frame, standing for skimage's constant-zero
    border).  Returns the number of sub-iterations run.
    """
    h, w = img.shape
    flat = img.ravel()
    offs = np.array([1, -w + 1, -w, -w - 1, -1, w - 1, w, w + 1], dtype=np.int64)

    fg = nonzero_indices(flat)
    n_fg = fg.size
    cur = np.empty(n_fg, dtype=np.int32)
    nxt = np.empty(n_fg, dtype=np.int32)
    deleted = np.empty(n_fg, dtype=np.int32)
    # owed[p]: evaluations still owed to p since its neighbourhood last
    # changed (0 = not queued)
    owed = np.zeros(flat.size, dtype=np.uint8)

    n_cur = 0
    for p in fg:
        for k in range(8):
            if flat[p + offs[k]] == 0:
                cur[n_cur] = p
                n_cur += 1
                owed[p] = 2
                break

    sub = 0
    while n_cur > 0:
        lut = lut_odd if sub % 2 == 0 else lut_even
        n_del = 0
        n_nxt = 0
        for i in range(n_cur):
            p = cur[i]
            code = 0
            for k in range(8):
                code |= flat[p + offs[k]] << k
            if lut[code]:
                deleted[n_del] = p
                n_del += 1
                owed[p] = 0
            else:
                owed[p] -= 1  # survived this kind of sub-iteration
                if owed[p] > 0:
                    nxt[n_nxt] = p
                    n_nxt += 1
        for j in range(n_del):
            flat[deleted[j]] = 0
        for j in range(n_del):
            p = deleted[j]
            for k in range(8):
                q = p + offs[k]
                if flat[q]:
                    if owed[q] == 0:
                        nxt[n_nxt] = q
                        n_nxt += 1
                    owed[q] = 2
        cur, nxt = nxt, cur
        n_cur = n_nxt
        sub += 1
    return sub
