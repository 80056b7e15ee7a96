"""Compiled kernels on padded skeleton images (one-pixel zero frame):
end and branch points, spur pruning, shortest paths, length, branch labels.

All take a C-contiguous uint8 0/1 image with a zero frame and work on flat
indices; the frame means neighbour offsets never leave the array.  Public
wrappers: :mod:`fibrobot_core.vision.pruning`, :mod:`fibrobot_core.vision.skeleton`.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

from fibrobot_core.vision._thinning_kernel import nonzero_indices


@njit(cache=True, nogil=True)
def _offsets(w):
    return np.array([1, -w + 1, -w, -w - 1, -1, w - 1, w, w + 1], dtype=np.int64)


@njit(cache=True, nogil=True)
def _code(flat, p, offs):
    code = 0
    for k in range(8):
        code |= flat[p + offs[k]] << k
    return code


@njit(cache=True, nogil=True)
def foreground_indices(img):
    return nonzero_indices(img.ravel())


@njit(cache=True, nogil=True)
def classify_pixels(img, is_end, is_branch):
    """Flat indices of the end points and of the branch points of ``img``."""
    h, w = img.shape
    flat = img.ravel()
    offs = _offsets(w)
    pix = foreground_indices(img)
    ends = np.empty(pix.size, dtype=np.int64)
    branches = np.empty(pix.size, dtype=np.int64)
    ne = 0
    nb = 0
    for p in pix:
        c = _code(flat, p, offs)
        if is_end[c]:
            ends[ne] = p
            ne += 1
        elif is_branch[c]:
            branches[nb] = p
            nb += 1
    return ends[:ne], branches[:nb]


@njit(cache=True, nogil=True)
def prune_padded(img, max_spur_px, is_end, is_branch):
    """Niemistö et al. (2005) spur pruning in place (SPEC 3.3).

    Repeats until nothing changes: K = S without the 3x3 neighbourhoods of
    branch points; components of K that hold an end point of S and have at most
    ``max_spur_px - 1`` pixels are removed from S; then end points of S lying
    in the 3x3 neighbourhood of a branch point are removed.  A component of K
    that touches no junction neighbourhood is a curve of its own, not a spur,
    and is kept (so the result does not depend on what else is in the image).
    Returns the number of passes.
    """
    h, w = img.shape
    flat = img.ravel()
    offs = _offsets(w)
    # flags: 1 = end point of S, 2 = branch point, 4 = not in K, 8 = visited
    flags = np.zeros(flat.size, dtype=np.uint8)
    pix = foreground_indices(img)
    stack = np.empty(pix.size, dtype=np.int64)
    comp = np.empty(pix.size, dtype=np.int64)
    passes = 0
    while True:
        passes += 1
        changed = False
        n_branch = 0
        for p in pix:
            c = _code(flat, p, offs)
            f = 0
            if is_end[c]:
                f = 1
            elif is_branch[c]:
                f = 2
                n_branch += 1
            flags[p] = f
        if n_branch == 0:
            for p in pix:
                flags[p] = 0
            break
        for p in pix:
            if flags[p] & 2:
                flags[p] |= 4
                for k in range(8):
                    q = p + offs[k]
                    if flat[q]:
                        flags[q] |= 4
        # components of K holding an end point, small enough to be spurs
        for p0 in pix:
            if flags[p0] & 12:
                continue
            flags[p0] |= 8
            top = 0
            stack[top] = p0
            top += 1
            n = 0
            has_end = False
            attached = False
            while top > 0:
                top -= 1
                p = stack[top]
                comp[n] = p
                n += 1
                if flags[p] & 1:
                    has_end = True
                for k in range(8):
                    q = p + offs[k]
                    if flat[q]:
                        if flags[q] & 4:
                            attached = True  # touches a junction: a branch, not a separate curve
                        elif not (flags[q] & 8):
                            flags[q] |= 8
                            stack[top] = q
                            top += 1
            if has_end and attached and n <= max_spur_px - 1:
                for i in range(n):
                    flat[comp[i]] = 0
                changed = True
        # end points (of S as it is now) beside a branch point of this pass
        for p in pix:
            if flat[p] and (flags[p] & 4) and not (flags[p] & 2):
                if is_end[_code(flat, p, offs)]:
                    near_branch = False
                    for k in range(8):
                        if flags[p + offs[k]] & 2:
                            near_branch = True
                            break
                    if near_branch:
                        flat[p] = 0
                        changed = True
        for p in pix:
            flags[p] = 0
        if not changed:
            break
        n = 0
        for p in pix:
            if flat[p]:
                pix[n] = p
                n += 1
        pix = pix[:n]
    return passes


@njit(cache=True, nogil=True)
def geodesic_path(img, start, goal):
    """Shortest 8-connected path (steps 1 and sqrt 2) from ``start`` to ``goal``.

    Returns (flat indices from start to goal, length in px); an empty array and
    -1 when the goal cannot be reached.
    """
    h, w = img.shape
    flat = img.ravel()
    offs = _offsets(w)
    sq2 = np.sqrt(2.0)
    steps = np.array([1.0, sq2, 1.0, sq2, 1.0, sq2, 1.0, sq2])
    pix = foreground_indices(img)
    index = np.full(flat.size, -1, dtype=np.int64)
    for i in range(pix.size):
        index[pix[i]] = i
    dist = np.full(pix.size, np.inf)
    prev = np.full(pix.size, -1, dtype=np.int64)
    s = index[start]
    g = index[goal]
    dist[s] = 0.0
    heap = [(0.0, s)]
    while len(heap) > 0:
        d, i = heapq.heappop(heap)
        if d > dist[i]:
            continue
        if i == g:
            break
        p = pix[i]
        for k in range(8):
            q = p + offs[k]
            if flat[q]:
                j = index[q]
                nd = d + steps[k]
                if nd < dist[j]:
                    dist[j] = nd
                    prev[j] = i
                    heapq.heappush(heap, (nd, j))
    if not np.isfinite(dist[g]):
        return np.empty(0, dtype=np.int64), -1.0
    n = 1
    i = g
    while i != s:
        i = prev[i]
        n += 1
    out = np.empty(n, dtype=np.int64)
    i = g
    for m in range(n - 1, -1, -1):
        out[m] = pix[i]
        i = prev[i]
    return out, dist[g]


@njit(cache=True, nogil=True)
def skeleton_length(img):
    """Length of a skeleton in px: orthogonal steps count 1, diagonal steps
    sqrt 2, and a diagonal step that a corner pixel already bridges (a
    staircase) is not counted twice."""
    h, w = img.shape
    flat = img.ravel()
    sq2 = np.sqrt(2.0)
    total = 0.0
    for p in foreground_indices(img):
        # count each edge once: right, bottom, bottom-right, bottom-left
        if flat[p + 1]:
            total += 1.0
        if flat[p + w]:
            total += 1.0
        if flat[p + w + 1] and not (flat[p + 1] or flat[p + w]):
            total += sq2
        if flat[p + w - 1] and not (flat[p - 1] or flat[p + w]):
            total += sq2
    return total


@njit(cache=True, nogil=True)
def branch_labels(img, is_branch):
    """Label the branches of a padded skeleton: the 8-connected pieces left
    when the 3x3 neighbourhoods of branch points are cut out.

    Returns (flat indices of the skeleton pixels, their branch label; -1 for
    pixels of a junction neighbourhood, else 0..n-1, n).
    """
    h, w = img.shape
    flat = img.ravel()
    offs = _offsets(w)
    pix = foreground_indices(img)
    cut = np.zeros(flat.size, dtype=np.uint8)
    for p in pix:
        if is_branch[_code(flat, p, offs)]:
            cut[p] = 1
            for k in range(8):
                cut[p + offs[k]] = 1
    label_at = np.full(flat.size, -2, dtype=np.int32)
    for p in pix:
        label_at[p] = -1 if cut[p] else -3  # -3: in a branch, not yet labelled
    stack = np.empty(pix.size, dtype=np.int64)
    n = 0
    for p0 in pix:
        if label_at[p0] != -3:
            continue
        label_at[p0] = n
        top = 1
        stack[0] = p0
        while top > 0:
            top -= 1
            p = stack[top]
            for k in range(8):
                q = p + offs[k]
                if label_at[q] == -3:
                    label_at[q] = n
                    stack[top] = q
                    top += 1
        n += 1
    labels = np.empty(pix.size, dtype=np.int32)
    for i in range(pix.size):
        labels[i] = label_at[pix[i]]
    return pix, labels, n
