"""Comparing a reconstruction with a reference 3D curve (the thesis's
comparison with µCT): point-to-curve distances, coverage, mismatches, and
an optional rigid ICP alignment for references in another frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.stereo.curves import resample


@dataclass(frozen=True)
class CurveComparison:
    mean_um: float  # mean distance of the reconstruction's points from the reference curve
    max_um: float
    coverage: float  # share of the reference within ``cover_um`` of the reconstruction
    distances_um: np.ndarray
    rotation: np.ndarray  # the ICP alignment applied to the reconstruction (identity without ICP)
    translation: np.ndarray


def _point_to_curve(points: np.ndarray, curve: np.ndarray, step_um: float = 2.0) -> np.ndarray:
    """Exact distance from each point to the polyline ``curve``: to the two
    segments beside its nearest vertex of the curve resampled at ``step_um``
    (exact when the curve bends less than a right angle within a step)."""
    dense = resample(curve, step_um)
    if len(dense) < 2:
        return np.linalg.norm(points - dense[0], axis=1)
    _d, idx = cKDTree(dense).query(points)
    best = np.full(len(points), np.inf)
    for offset in (-1, 0):
        i = np.clip(idx + offset, 0, len(dense) - 2)
        a, b = dense[i], dense[i + 1]
        ab = b - a
        t = np.clip(np.sum((points - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    return best


def _kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimizing |R a + t - b|."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _s, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    R = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return R, cb - R @ ca


def compare_curves(reconstruction_um, reference_um, *, align: bool = False, cover_um: float = 30.0,
                   iterations: int = 50) -> CurveComparison:
    """Distances of ``reconstruction_um`` (N, 3) from ``reference_um`` (M, 3),
    after a rigid ICP alignment if ``align``."""
    rec = np.asarray(reconstruction_um, dtype=np.float64)
    ref = np.asarray(reference_um, dtype=np.float64)
    R, t = np.eye(3), np.zeros(3)
    if align:
        dense = resample(ref, 1.0)
        tree = cKDTree(dense)
        moved = rec.copy()
        for _ in range(iterations):
            _d, idx = tree.query(moved)
            dR, dt = _kabsch(moved, dense[idx])
            moved = moved @ dR.T + dt
            R, t = dR @ R, dR @ t + dt
            if np.linalg.norm(dt) < 1e-4 and np.allclose(dR, np.eye(3), atol=1e-8):
                break
        rec = moved
    d = _point_to_curve(rec, ref)
    back = cKDTree(resample(rec, 1.0)).query(resample(ref, 1.0))[0]
    return CurveComparison(mean_um=float(d.mean()), max_um=float(d.max()), coverage=float(np.mean(back <= cover_um)),
                           distances_um=d, rotation=R, translation=t)
