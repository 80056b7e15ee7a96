"""The Oxford VGG "Model House" sequence in ../shared/data/multiview/house."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def load_house(root: Path):
    """(points3d (N, 3), matrices [10 x (3, 4)], corners [10 x (M_v, 2)],
    nview (N, 10) corner index per view or -1)."""
    house = root / "multiview" / "house"
    points = np.loadtxt(house / "3D" / "house.p3d")
    matrices = [np.loadtxt(house / "3D" / f"house.{v:03d}.P") for v in range(10)]
    corners = [np.loadtxt(house / "2D" / f"house.{v:03d}.corners") for v in range(10)]
    nview = np.loadtxt(house / "2D" / "house.nview-corners", dtype=int)
    return points, matrices, corners, nview


def view_correspondences(points, corners, nview, v):
    seen = nview[:, v] >= 0
    return corners[v][nview[seen, v]], points[seen], np.flatnonzero(seen)
