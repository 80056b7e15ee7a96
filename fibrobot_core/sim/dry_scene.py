"""Dry samples for Fibrobot II: curly 3D fibers lifted off the glass, bonds of
two fibers crossing at 40-90 degrees, and debris particles (SPEC 1 and 8).

Everything is placed from a seed with a gap between separate objects, so
each object's ground truth (:mod:`fibrobot_core.sim.scene_truth`) is what a
correct analysis should find.  In a bond the secondary fiber lies on the
primary at the crossing and bends down to its own resting height within a
few hundred µm on either side.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.sim.scene import (
    BondModel,
    DebrisModel,
    FiberModel,
    FiberScene,
    arc_length,
    brightness_along,
    curly_centerline,
    lift_along,
)

BRIDGE_UM = 150.0  # how quickly a secondary fiber settles from the crossing to its own height (assumed)


class _Occupancy:
    """Placed objects as point clouds with half widths, to keep new ones a gap away."""

    def __init__(self, gap_um: float):
        self.gap_um = gap_um
        self._items: list[tuple[cKDTree, float]] = []

    def free(self, xy: np.ndarray, half_width_um: float) -> bool:
        for tree, hw in self._items:
            limit = self.gap_um + half_width_um + hw
            if np.isfinite(tree.query(xy, k=1, distance_upper_bound=limit)[0]).any():
                return False
        return True

    def add(self, xy: np.ndarray, half_width_um: float) -> None:
        self._items.append((cKDTree(xy), half_width_um))


def _rotate(xy: np.ndarray, angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return xy @ np.array([[c, s], [-s, c]])


def _tangent(xy: np.ndarray, i: int) -> np.ndarray:
    d = xy[min(i + 1, len(xy) - 1)] - xy[max(i - 1, 0)]
    return d / np.linalg.norm(d)


def _single_crossing(xy1: np.ndarray, i1: int, w1: float, xy2: np.ndarray, i2: int, w2: float,
                     gap_um: float) -> bool:
    """True when the two centerlines come close only around their crossing."""
    s1, s2 = arc_length(xy1), arc_length(xy2)
    near = 2.5 * (w1 + w2)
    far1 = np.abs(s1 - s1[i1]) > near
    far2 = np.abs(s2 - s2[i2]) > near
    limit = (w1 + w2) / 2 + gap_um
    d1 = cKDTree(xy2).query(xy1[far1], k=1)[0] if far1.any() else np.array([np.inf])
    d2 = cKDTree(xy1).query(xy2[far2], k=1)[0] if far2.any() else np.array([np.inf])
    return bool(d1.min() > limit and d2.min() > limit)


def random_dry_scene(
    seed: int,
    *,
    n_fibers: int = 6,
    n_bonds: int = 2,
    n_debris: int = 8,
    field_um: tuple[float, float] = (4000.0, 3400.0),
    length_um: tuple[float, float] = (800.0, 3000.0),
    width_um: tuple[float, float] = (20.0, 50.0),
    curl_deg_per_mm: float = 60.0,
    max_lift_um: float = 200.0,
    bond_angle_deg: tuple[float, float] = (40.0, 90.0),
    debris_size_um: tuple[float, float] = (10.0, 60.0),
    brightness_low: tuple[float, float] = (40.0, 80.0),
    brightness_ratio: tuple[float, float] = (1.5, 3.0),
    margin_um: float = 80.0,
    gap_um: float = 120.0,
    sample_step_um: float = 4.0,
    max_tries: int = 400,
) -> FiberScene:
    """Bonds first (they need the most room), then separate fibers, then
    debris, each ``gap_um`` clear of everything placed before."""
    rng = np.random.default_rng(seed)
    fx, fy = field_um
    occupancy = _Occupancy(gap_um)
    fibers: list[FiberModel] = []
    bonds: list[BondModel] = []

    def place(xy: np.ndarray, half_width: float) -> np.ndarray | None:
        lo = xy.min(axis=0) - half_width - margin_um
        hi = xy.max(axis=0) + half_width + margin_um
        room = np.array([fx, fy]) - (hi - lo)
        if np.any(room < 0):
            return None
        return xy - lo + rng.uniform(0, 1, 2) * room

    def fiber(xy: np.ndarray, width: float, z: np.ndarray) -> FiberModel:
        s = arc_length(xy)
        return FiberModel(centerline_um=np.column_stack([xy, z]), width_um=float(width),
                          brightness=brightness_along(rng, s, brightness_low, brightness_ratio))

    for _ in range(n_bonds):
        for _attempt in range(max_tries):
            w1, w2 = rng.uniform(*width_um, 2)
            xy1 = curly_centerline(rng, rng.uniform(*length_um), step_um=sample_step_um,
                                   curl_deg_per_mm=curl_deg_per_mm)
            xy2 = curly_centerline(rng, rng.uniform(*length_um), step_um=sample_step_um,
                                   curl_deg_per_mm=curl_deg_per_mm)
            i1 = int(rng.uniform(0.35, 0.65) * (len(xy1) - 1))
            i2 = int(rng.uniform(0.3, 0.7) * (len(xy2) - 1))
            t1, t2 = _tangent(xy1, i1), _tangent(xy2, i2)
            angle = np.radians(rng.uniform(*bond_angle_deg)) * rng.choice([-1.0, 1.0])
            turn = np.arctan2(t1[1], t1[0]) + angle - np.arctan2(t2[1], t2[0])
            xy2 = _rotate(xy2 - xy2[i2], turn) + xy1[i1]
            if not _single_crossing(xy1, i1, w1, xy2, i2, w2, gap_um / 2):
                continue
            both = place(np.vstack([xy1, xy2]), max(w1, w2) / 2)
            if both is None:
                continue
            xy1, xy2 = both[: len(xy1)], both[len(xy1):]
            half = max(w1, w2) / 2
            if not (occupancy.free(xy1, half) and occupancy.free(xy2, half)):
                continue
            break
        else:
            raise RuntimeError(f"could not place bond {len(bonds) + 1} in {max_tries} tries; lower n_bonds")
        s1, s2 = arc_length(xy1), arc_length(xy2)
        z1 = w1 / 2 + lift_along(rng, s1, max_lift_um / 2)  # a bonded primary lies lower than a free fiber
        base2 = w2 / 2 + lift_along(rng, s2, max_lift_um / 2)
        z_contact = z1[i1] + w1 / 2
        settle = np.exp(-(((s2 - s2[i2]) / BRIDGE_UM) ** 2))
        z2 = base2 + (z_contact + w2 / 2 - base2[i2]) * settle
        z2 = np.maximum(z2, w2 / 2)
        k = len(fibers)
        fibers += [fiber(xy1, w1, z1), fiber(xy2, w2, z2)]
        t1, t2 = _tangent(xy1, i1), _tangent(xy2, i2)
        crossing_angle = np.degrees(np.arccos(min(1.0, abs(float(t1 @ t2)))))
        bonds.append(BondModel(primary=k, secondary=k + 1,
                               crossing_um=(float(xy1[i1, 0]), float(xy1[i1, 1]), float(z_contact)),
                               angle_deg=float(crossing_angle)))
        occupancy.add(xy1, half)
        occupancy.add(xy2, half)

    for _ in range(n_fibers):
        for _attempt in range(max_tries):
            width = rng.uniform(*width_um)
            xy = place(curly_centerline(rng, rng.uniform(*length_um), step_um=sample_step_um,
                                        curl_deg_per_mm=curl_deg_per_mm), width / 2)
            if xy is not None and occupancy.free(xy, width / 2):
                break
        else:
            raise RuntimeError(f"could not place fiber {len(fibers) + 1} in {max_tries} tries; lower n_fibers")
        fibers.append(fiber(xy, width, width / 2 + lift_along(rng, arc_length(xy), max_lift_um)))
        occupancy.add(xy, width / 2)

    debris: list[DebrisModel] = []
    for _ in range(n_debris):
        for _attempt in range(max_tries):
            axes = tuple(sorted(rng.uniform(*debris_size_um, 2), reverse=True))
            centre = rng.uniform([margin_um, margin_um], [fx - margin_um, fy - margin_um])
            if occupancy.free(centre[None, :], axes[0] / 2):
                break
        else:
            raise RuntimeError(f"could not place debris particle {len(debris) + 1}; lower n_debris")
        debris.append(DebrisModel(centre_um=(float(centre[0]), float(centre[1]), float(axes[1] / 2)),
                                  axes_um=(float(axes[0]), float(axes[1])), heading_deg=float(rng.uniform(0, 180)),
                                  brightness=float(rng.uniform(60.0, 200.0))))
        occupancy.add(centre[None, :], axes[0] / 2)
    return FiberScene(fibers=tuple(fibers), field_um=(float(fx), float(fy)), bonds=tuple(bonds),
                      debris=tuple(debris))
