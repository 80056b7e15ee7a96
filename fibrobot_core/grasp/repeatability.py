"""Repeatability of grasp choices over orientations of the same scene.

Two choices are the same fiber when their grasp-point midpoints lie within
``same_fiber_um`` (60 µm) after mapping back to the first orientation.
Agreement = share of the fibers chosen in any orientation that are chosen in
all of them; spread = per fiber chosen in all, the largest displacement of a
grasp point from the first orientation, averaged over fibers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def rot90_point_back(points_uv: np.ndarray, k: int, rotated_shape: tuple[int, int]) -> np.ndarray:
    """Map (u, v) points of ``np.rot90(image, k)`` back to ``image``'s pixels."""
    pts = np.asarray(points_uv, dtype=np.float64).copy()
    h, w = rotated_shape
    for _ in range(k % 4):
        # np.rot90 once: out[i, j] = a[j, n - 1 - i]  (a: m x n, out: n x m)
        u, v = pts[..., 0].copy(), pts[..., 1].copy()
        n = h  # the rotated image's row count is the original's column count
        pts[..., 0], pts[..., 1] = n - 1 - v, u
        h, w = w, h
    return pts


@dataclass
class Repeatability:
    n_chosen_any: int
    n_chosen_all: int
    spreads_um: list[float]

    @property
    def agreement(self) -> float:
        return self.n_chosen_all / self.n_chosen_any if self.n_chosen_any else 1.0

    @property
    def mean_spread_um(self) -> float:
        return float(np.mean(self.spreads_um)) if self.spreads_um else 0.0

    def add(self, other: Repeatability) -> None:
        self.n_chosen_any += other.n_chosen_any
        self.n_chosen_all += other.n_chosen_all
        self.spreads_um.extend(other.spreads_um)


def repeatability(choices: list[list[np.ndarray]], *, um_per_px: float, same_fiber_um: float = 60.0) -> Repeatability:
    """``choices[k]``: the (2, 2) grasp-point pairs chosen in orientation k,
    already mapped back to orientation 0's pixels."""
    tol = same_fiber_um / um_per_px
    clusters: list[list[tuple[int, np.ndarray]]] = []  # one per distinct fiber: (orientation, pair)
    for k, pairs in enumerate(choices):
        for pair in pairs:
            mid = pair.mean(axis=0)
            for cluster in clusters:
                if all(o != k for o, _ in cluster) and np.hypot(*(cluster[0][1].mean(axis=0) - mid)) <= tol:
                    cluster.append((k, pair))
                    break
            else:
                clusters.append([(k, pair)])
    n_views = len(choices)
    spreads = []
    for cluster in clusters:
        if len(cluster) == n_views:
            first = dict(cluster)[0]
            spreads.append(max(_max_point_shift(first, pair) for _, pair in cluster) * um_per_px)
    return Repeatability(n_chosen_any=len(clusters), n_chosen_all=len(spreads), spreads_um=spreads)


def _max_point_shift(a: np.ndarray, b: np.ndarray) -> float:
    """Largest displacement of a grasp point, pairing the points the closer way."""
    straight = np.hypot(*(a - b).T)
    crossed = np.hypot(*(a - b[::-1]).T)
    return float(straight.max() if straight.mean() <= crossed.mean() else crossed.max())
