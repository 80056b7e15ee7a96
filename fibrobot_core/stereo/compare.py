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


def _point_to_curve(points: np.ndarray, curve: np.ndarray, step_um: float = 0.5) -> np.ndarray:
    dense = resample(curve, step_um)
    return cKDTree(dense).query(points)[0]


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
