"""Fabbri & Kimia's synthetic multiview curves in ../shared/data/multiview/synthcurves."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def load_synthcurves(root: Path, views=(0, 1)):
    """(curves: list of (M_i, 3) 3D samples, matrices: list of (3, 4), projections: per view a list of (M_i, 2))."""
    base = root / "multiview" / "synthcurves"
    K = np.loadtxt(base / "calib.intrinsic")
    pts = np.loadtxt(base / "crv-3D-pts.txt")
    ids = np.loadtxt(base / "crv-ids.txt").astype(int)
    matrices, projections = [], []
    for v in views:
        ext = np.loadtxt(base / f"frame_{v:04d}.extrinsic")
        R, C = ext[:3], ext[3]
        matrices.append(K @ np.column_stack([R, -R @ C]))
        uv = np.loadtxt(base / f"frame_{v:04d}-pts-2D.txt")
        projections.append([uv[ids == i] for i in np.unique(ids)])
    curves = [pts[ids == i] for i in np.unique(ids)]
    return curves, matrices, projections
