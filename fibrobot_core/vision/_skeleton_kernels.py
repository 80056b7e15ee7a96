"""Compiled kernels on padded skeleton images (one-pixel zero frame).

All take a C-contiguous uint8 0/1 image with a zero frame and work on flat
indices; the frame means neighbour offsets never leave the array.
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


@njit(cache=True, nogil=True)
def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True, nogil=True)
def highest_intact_level(
    values, inside, ref_px, ref_branch, n_branches, branch_tolerance_px, levels, min_size, intact_fraction,
    out_mask,
):
    """The per-object iterative threshold of SPEC 3.1 in one pass.

    Pixels of the object (``inside``, 2D uint8) are added in descending grey
    level to a union-find.  After each level T of ``levels`` (descending), the
    object is intact when exactly one component has at least ``min_size``
    pixels and that component comes within one pixel of at least
    ``intact_fraction`` of the reference skeleton pixels ``ref_px`` (flat
    indices of the skeleton of the whole object), and no branch of it
    (``ref_branch``: label per pixel, -1 at junctions) has more than
    ``max(branch_tolerance_px, (1 - intact_fraction) * its length)`` pixels
    uncovered: no end and no middle section has dropped out, also in an object
    where several fibers cross.  Returns the index of the
    first such level, or -1; for a found level ``out_mask`` (2D uint8, zeroed
    by the caller) receives the component.
    """
    h, w = values.shape
    vflat = values.ravel()
    mflat = inside.ravel()
    n_levels = levels.size
    # compact numbering of the object's pixels
    pixel = nonzero_indices(mflat)
    n = pixel.size
    node = np.zeros(h * w, dtype=np.int32)  # pixel -> 1 + compact index (0: not in the object)
    bucket = np.empty(n, dtype=np.int32)
    per_bucket = np.zeros(n_levels + 1, dtype=np.int64)
    for i in range(n):
        p = pixel[i]
        node[p] = i + 1
        # first level (descending) that v reaches: binary search
        v = vflat[p]
        lo = 0
        hi = n_levels
        while lo < hi:
            mid = (lo + hi) // 2
            if v >= levels[mid]:
                hi = mid
            else:
                lo = mid + 1
        bucket[i] = lo
        per_bucket[lo] += 1
    starts = np.zeros(n_levels + 2, dtype=np.int64)
    for b in range(n_levels + 1):
        starts[b + 1] = starts[b] + per_bucket[b]
    order = np.empty(n, dtype=np.int64)
    fill = starts[:-1].copy()
    for i in range(n):
        b = bucket[i]
        order[fill[b]] = i
        fill[b] += 1
    n_ref = ref_px.size
    rflat = np.zeros(h * w, dtype=np.uint8)
    for p in ref_px:
        rflat[p] = 1
    branch_len = np.zeros(n_branches, dtype=np.int64)
    for br in ref_branch:
        if br >= 0:
            branch_len[br] += 1
    uncovered = np.zeros(n_branches, dtype=np.int64)
    # near[p] = 1 once any added pixel lies within one pixel of reference
    # pixel p: an upper bound of the coverage, kept up to date as pixels are
    # added, so the exact check runs only at levels that can pass it
    near = np.zeros(h * w, dtype=np.uint8)
    n_near = 0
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
            root = i  # root of the component i belongs to, kept current
            p = pixel[i]
            r0 = p // w
            c0 = p - r0 * w
            for dr in range(-1, 2):
                r = r0 + dr
                if r < 0 or r >= h:
                    continue
                for dc in range(-1, 2):
                    c = c0 + dc
                    if c < 0 or c >= w:
                        continue
                    q = r * w + c
                    if rflat[q] and not near[q]:
                        near[q] = 1
                        n_near += 1
                    if dr == 0 and dc == 0:
                        continue
                    j = node[q] - 1
                    if j < 0 or parent[j] < 0:
                        continue
                    z = _find(parent, j)
                    if z == root:
                        continue
                    before = (size[root] >= min_size) + (size[z] >= min_size)
                    if size[root] < size[z]:
                        root, z = z, root
                    parent[z] = root
                    size[root] += size[z]
                    big += (size[root] >= min_size) - before
        if big != 1 or n_near < intact_fraction * n_ref:
            continue
        covered = 0
        uncovered[:] = 0
        for t in range(n_ref):
            p = ref_px[t]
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
                    j = node[r * w + c] - 1
                    if j >= 0 and parent[j] >= 0 and size[_find(parent, j)] >= min_size:
                        hit = True
                        break
            if hit:
                covered += 1
            elif ref_branch[t] >= 0:
                uncovered[ref_branch[t]] += 1
        if covered < intact_fraction * n_ref:
            continue
        ends_kept = True
        for br in range(n_branches):
            if uncovered[br] > max(branch_tolerance_px, (1.0 - intact_fraction) * branch_len[br]):
                ends_kept = False
                break
        if ends_kept:
            oflat = out_mask.ravel()
            for i in range(n):
                if parent[i] >= 0 and size[_find(parent, i)] >= min_size:
                    oflat[pixel[i]] = 1
            return b
    return -1


@njit(cache=True, nogil=True)
def label_boxes(mask, labels, n_labels):
    """Bounding boxes and areas of labelled components, in OpenCV's stats
    layout (left, top, width, height, area) per label; only the pixels of
    ``mask`` (2D uint8) are visited."""
    h, w = mask.shape
    stats = np.zeros((n_labels, 5), dtype=np.int64)
    lo_c = np.full(n_labels, w, dtype=np.int64)
    lo_r = np.full(n_labels, h, dtype=np.int64)
    hi_c = np.full(n_labels, -1, dtype=np.int64)
    hi_r = np.full(n_labels, -1, dtype=np.int64)
    lflat = labels.ravel()
    for p in nonzero_indices(mask.ravel()):
        lab = lflat[p]
        r = p // w
        c = p - r * w
        if c < lo_c[lab]:
            lo_c[lab] = c
        if c > hi_c[lab]:
            hi_c[lab] = c
        if r < lo_r[lab]:
            lo_r[lab] = r
        if r > hi_r[lab]:
            hi_r[lab] = r
        stats[lab, 4] += 1
    for lab in range(1, n_labels):
        stats[lab, 0] = lo_c[lab]
        stats[lab, 1] = lo_r[lab]
        stats[lab, 2] = hi_c[lab] - lo_c[lab] + 1
        stats[lab, 3] = hi_r[lab] - lo_r[lab] + 1
    return stats


@njit(cache=True, nogil=True)
def distances_to_background(mask, points_r, points_c, max_radius):
    """Exact Euclidean distance (px) from each point to the nearest pixel
    outside ``mask`` (2D uint8; beyond its edge counts as outside), searched up
    to ``max_radius``; points deeper than that get ``max_radius``."""
    h, w = mask.shape
    out = np.empty(points_r.size, dtype=np.float64)
    for i in range(points_r.size):
        r0 = points_r[i]
        c0 = points_c[i]
        best = max_radius * max_radius + 1
        for k in range(1, max_radius + 1):
            if k * k >= best:
                break
            for dr in range(-k, k + 1):
                step = 1 if (dr == -k or dr == k) else 2 * k
                for dc in range(-k, k + 1, step):
                    r = r0 + dr
                    c = c0 + dc
                    if r < 0 or r >= h or c < 0 or c >= w or mask[r, c] == 0:
                        d = dr * dr + dc * dc
                        if d < best:
                            best = d
        out[i] = min(np.sqrt(best), max_radius)
    return out


@njit(cache=True, nogil=True)
def edge_refined_mask(grey, peak, low_mask, core, fraction):
    """Pixels of ``low_mask`` with ``grey >= fraction * peak``, plus ``core``,
    keeping only what is 8-connected to ``core`` (all 2D, same shape; masks
    uint8).  Returns a new uint8 mask."""
    h, w = grey.shape
    gflat = grey.ravel()
    pflat = peak.ravel()
    lflat = low_mask.ravel()
    cflat = core.ravel()
    out = np.zeros(h * w, dtype=np.uint8)  # 0 unseen, 1 kept
    stack = np.empty(h * w, dtype=np.int64)  # each pixel is pushed at most once
    top = 0
    for p in nonzero_indices(cflat):
        out[p] = 1
        stack[top] = p
        top += 1
    while top > 0:
        top -= 1
        p = stack[top]
        r0 = p // w
        c0 = p - r0 * w
        for dr in range(-1, 2):
            r = r0 + dr
            if r < 0 or r >= h:
                continue
            for dc in range(-1, 2):
                c = c0 + dc
                if c < 0 or c >= w:
                    continue
                q = r * w + c
                if out[q]:
                    continue
                if cflat[q] or (lflat[q] and gflat[q] >= fraction * pflat[q]):
                    out[q] = 1
                    stack[top] = q
                    top += 1
    return out.reshape(h, w)
