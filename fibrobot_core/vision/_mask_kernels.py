"""Compiled kernels of the segmentation on 2D masks and grey images (no
frame needed; bounds are checked): the per-object highest intact threshold,
component boxes, distances to the background, edge refinement.

Masks are C-contiguous uint8 0/1 images.  Public wrappers:
:mod:`fibrobot_core.vision.segmentation`, :mod:`fibrobot_core.vision.skeleton`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fibrobot_core.vision._thinning_kernel import nonzero_indices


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
