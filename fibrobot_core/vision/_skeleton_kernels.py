"""Compiled kernels on padded skeleton images (one-pixel zero frame).

All take a C-contiguous uint8 0/1 image with a zero frame and work on flat
indices; the frame means neighbour offsets never leave the array.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit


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
    flat = img.ravel()
    n = 0
    for p in range(flat.size):
        if flat[p]:
            n += 1
    out = np.empty(n, dtype=np.int64)
    n = 0
    for p in range(flat.size):
        if flat[p]:
            out[n] = p
            n += 1
    return out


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
    in the 3x3 neighbourhood of a branch point are removed.  Returns the number
    of passes.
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
            while top > 0:
                top -= 1
                p = stack[top]
                comp[n] = p
                n += 1
                if flags[p] & 1:
                    has_end = True
                for k in range(8):
                    q = p + offs[k]
                    if flat[q] and not (flags[q] & 12):
                        flags[q] |= 8
                        stack[top] = q
                        top += 1
            if has_end and n <= max_spur_px - 1:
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
def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True, nogil=True)
def highest_intact_level(values, inside, reference, levels, min_size, intact_fraction, out_mask):
    """The per-object iterative threshold of SPEC 3.1 in one pass.

    Pixels of the object (``inside``, 2D uint8) are added in descending grey
    level to a union-find.  After each level T of ``levels`` (descending), the
    object is intact when exactly one component has at least ``min_size``
    pixels and that component comes within one pixel of at least
    ``intact_fraction`` of the ``reference`` skeleton pixels (the skeleton of
    the whole object).  Returns the index of the first such level, or -1; for a
    found level ``out_mask`` (2D uint8, zeroed by the caller) receives the
    component.
    """
    h, w = values.shape
    vflat = values.ravel()
    mflat = inside.ravel()
    rflat = reference.ravel()
    n_levels = levels.size
    # compact numbering of the object's pixels
    node = np.full(h * w, -1, dtype=np.int32)
    n = 0
    for p in range(h * w):
        if mflat[p]:
            node[p] = n
            n += 1
    pixel = np.empty(n, dtype=np.int64)
    bucket = np.empty(n, dtype=np.int32)
    per_bucket = np.zeros(n_levels + 1, dtype=np.int64)
    for p in range(h * w):
        i = node[p]
        if i >= 0:
            pixel[i] = p
            v = vflat[p]
            b = n_levels
            for k in range(n_levels):
                if v >= levels[k]:
                    b = k
                    break
            bucket[i] = b
            per_bucket[b] += 1
    starts = np.zeros(n_levels + 2, dtype=np.int64)
    for b in range(n_levels + 1):
        starts[b + 1] = starts[b] + per_bucket[b]
    order = np.empty(n, dtype=np.int64)
    fill = starts[:-1].copy()
    for i in range(n):
        b = bucket[i]
        order[fill[b]] = i
        fill[b] += 1
    n_ref = 0
    for p in range(h * w):
        if rflat[p]:
            n_ref += 1
    ref_px = np.empty(n_ref, dtype=np.int64)
    n_ref = 0
    for p in range(h * w):
        if rflat[p]:
            ref_px[n_ref] = p
            n_ref += 1
    parent = np.full(n, -1, dtype=np.int32)
    size = np.zeros(n, dtype=np.int32)
    big = 0
    for b in range(n_levels):
        for idx in range(starts[b], starts[b + 1]):
            i = order[idx]
            parent[i] = i
            size[i] = 1
            if min_size <= 1:
                big += 1
            p = pixel[i]
            r0 = p // w
            c0 = p - r0 * w
            for dr in range(-1, 2):
                r = r0 + dr
                if r < 0 or r >= h:
                    continue
                for dc in range(-1, 2):
                    c = c0 + dc
                    if (dr == 0 and dc == 0) or c < 0 or c >= w:
                        continue
                    j = node[r * w + c]
                    if j < 0 or parent[j] < 0:
                        continue
                    a = _find(parent, i)
                    z = _find(parent, j)
                    if a == z:
                        continue
                    before = (size[a] >= min_size) + (size[z] >= min_size)
                    if size[a] < size[z]:
                        a, z = z, a
                    parent[z] = a
                    size[a] += size[z]
                    big += (size[a] >= min_size) - before
        if big != 1:
            continue
        covered = 0
        for p in ref_px:
            r0 = p // w
            c0 = p - r0 * w
            hit = False
            for dr in range(-1, 2):
                r = r0 + dr
                if r < 0 or r >= h or hit:
                    continue
                for dc in range(-1, 2):
                    c = c0 + dc
                    if c < 0 or c >= w:
                        continue
                    j = node[r * w + c]
                    if j >= 0 and parent[j] >= 0 and size[_find(parent, j)] >= min_size:
                        hit = True
                        break
            if hit:
                covered += 1
        if covered >= intact_fraction * n_ref:
            oflat = out_mask.ravel()
            for i in range(n):
                if parent[i] >= 0 and size[_find(parent, i)] >= min_size:
                    oflat[pixel[i]] = 1
            return b
    return -1
