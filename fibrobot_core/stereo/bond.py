"""Bonds in two views (SPEC 6.2): split each view's bond skeleton into its
four arms at the bond, sort them clockwise around the bond centre, join
opposite arms into the two fibers, pair the fibers between the views, and
reconstruct each; the bond point is where the two 3D fibers come closest.

The fibers are paired between the views by epipolar consistency rather
than by k-nearest neighbours of 2D positions: the tilted views shift the
fibers by their height, and the epipolar geometry is what says which is
which.  A cheap test (how much of each fiber's path has the other view's
candidate on its epipolar lines) decides when one pairing is clearly
better; otherwise both pairings are reconstructed and the one that
corresponds over the whole length is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo.epipolar import fundamental_matrix
from fibrobot_core.stereo.reconstruct import CurveReconstruction, reconstruct_curve
from fibrobot_core.vision.skeleton import shortest_path


@dataclass(frozen=True)
class BondSplit:
    """One view's bond: the centre (u, v) and two fiber paths through it, each
    ordered end to end, in full-frame pixels."""

    centre_px: np.ndarray
    fibers_px: tuple[np.ndarray, np.ndarray]
    arm_angles_deg: tuple[float, ...]  # of the four arms, clockwise from +u (image v down)


def split_bond(obj) -> BondSplit:
    """The two fibers of a bond object (a :class:`~fibrobot_core.analysis.DetectedObject`
    of class "bond")."""
    if obj.object_class != "bond":
        raise BadInputError(f"object {obj.id} is a {obj.object_class}, not a bond: {obj.reason}")
    skel = obj.skeleton
    u0, v0 = obj.bbox_px[0], obj.bbox_px[1]

    def skeleton_path(a_uv, b_uv) -> tuple[np.ndarray, float]:
        """The skeleton path from a to b (full-frame (u, v)) as full-frame (u, v), and its length."""
        rc, length = shortest_path(skel, (a_uv[1] - v0, a_uv[0] - u0), (b_uv[1] - v0, b_uv[0] - u0))
        return np.column_stack([rc[:, 1] + u0, rc[:, 0] + v0]).astype(np.float64), length

    branches = np.asarray(obj.branch_points_px)
    ends = np.asarray(obj.end_points_px)
    if len(ends) != 4 or len(branches) not in (1, 2):
        raise BadInputError(f"bond {obj.id}: needs 4 end points and 1 or 2 branch points, has {len(ends)} and "
                            f"{len(branches)}")
    centre = branches.mean(axis=0)
    arms = []
    for end in ends:
        best = None
        for b in branches:
            arm, length = skeleton_path(end, b)
            if length >= 0 and (best is None or length < best[1]):
                best = (arm, length, tuple(b))
        if best is None:
            raise BadInputError(f"bond {obj.id}: an end is not connected to the bond")
        arms.append((best[0][::-1], best[2]))  # from the branch point out to the end
    # direction of each arm seen from the centre, a few widths out (not the skeleton's kink at the crossing)
    reach = max(3.0, 3.0 * obj.width_um / obj.um_per_px)
    angles = []
    for path, _b in arms:
        d = np.linalg.norm(path - centre, axis=1)
        k = int(np.argmin(np.abs(d - reach))) if d.max() > reach else len(path) - 1
        v = path[k] - centre
        angles.append(float(np.degrees(np.arctan2(v[1], v[0])) % 360.0))
    order = np.argsort(angles)  # clockwise on screen (v points down)
    arms = [arms[i] for i in order]
    angles = [angles[i] for i in order]
    fibers = []
    for a, c in ((0, 2), (1, 3)):
        (pa, ba), (pc, bc) = arms[a], arms[c]
        middle = np.empty((0, 2))
        if ba != bc:  # two branch points: the fiber runs between them
            link, length = skeleton_path(ba, bc)
            if length < 0:
                raise BadInputError(f"bond {obj.id}: its two branch points are not connected")
            middle = link[1:-1]
        fibers.append(np.vstack([pa[::-1], middle, pc]))
    return BondSplit(centre_px=centre, fibers_px=(fibers[0], fibers[1]), arm_angles_deg=tuple(angles))


def _epipolar_support(F: np.ndarray, path1: np.ndarray, path2: np.ndarray, tol_px: float = 2.0) -> float:
    """Share of (every 4th point of) ``path1`` whose epipolar line passes within
    ``tol_px`` of ``path2``."""
    x1 = np.column_stack([path1[::4], np.ones(len(path1[::4]))])
    lines = x1 @ F.T  # l2 = F x1
    lines /= np.hypot(lines[:, 0], lines[:, 1])[:, None]
    x2 = np.column_stack([path2[::2], np.ones(len(path2[::2]))])
    return float(np.mean(np.min(np.abs(lines @ x2.T), axis=1) <= tol_px))


def _pairings_to_try(P1, P2, fibers1, fibers2, clear_margin: float = 0.25):
    """The pairing(s) of view-1 fibers to view-2 fibers worth reconstructing:
    the one with clearly more epipolar support, or both when it is close."""
    F = fundamental_matrix(P1, P2)
    support = {}
    for perm in ((0, 1), (1, 0)):
        support[perm] = min(min(_epipolar_support(F, fibers1[i], fibers2[j]),
                                _epipolar_support(F.T, fibers2[j], fibers1[i])) for i, j in enumerate(perm))
    ranked = sorted(support, key=support.get, reverse=True)
    if support[ranked[0]] - support[ranked[1]] >= clear_margin:
        return ranked[:1]
    return ranked


@dataclass(frozen=True)
class BondReconstruction:
    fibers: tuple[CurveReconstruction, CurveReconstruction]  # view-1 fiber order
    bond_point_um: np.ndarray  # midway between the fibers where they come closest
    gap_um: float  # the centerlines' distance there (about the two half widths when bonded)
    upper: int  # which fiber lies on top at the bond (0 or 1)
    reason: str | None


def reconstruct_bond(P1, P2, bond1, bond2, **trust) -> BondReconstruction:
    """Both fibers of a bond seen as ``bond1`` in view 1 and ``bond2`` in view 2
    (:class:`BondSplit` each, or bond objects).  Each fiber is matched with the
    epipolar method (an arm cut at the bond has too few curvature change points);
    ``trust``: :func:`reconstruct_curve`'s limits (``max_residual_px``,
    ``max_uncertainty_um``, ``max_uncertain_share``), default its own."""
    s1 = bond1 if isinstance(bond1, BondSplit) else split_bond(bond1)
    s2 = bond2 if isinstance(bond2, BondSplit) else split_bond(bond2)
    options = []
    for perm in _pairings_to_try(P1, P2, s1.fibers_px, s2.fibers_px):
        recs = []
        for i, j in enumerate(perm):
            try:
                recs.append(reconstruct_curve(P1, P2, s1.fibers_px[i], s2.fibers_px[j], method="epipolar",
                                              **trust))
            except BadInputError:
                recs = None
                break
        if recs is not None:  # the pairing under which both fibers correspond over their whole length
            options.append((-min(r.matched_share for r in recs), max(r.residual_px for r in recs), recs))
    if not options:
        raise BadInputError("the bond's fibers do not correspond between the views")
    _share, _res, (a, b) = min(options, key=lambda t: (t[0], t[1]))
    d, idx = cKDTree(b.centerline_um).query(a.centerline_um)
    k = int(np.argmin(d))
    pa, pb = a.centerline_um[k], b.centerline_um[idx[k]]
    reasons = [f"fiber {n + 1}: {r.reason}" for n, r in enumerate((a, b)) if r.reason]
    return BondReconstruction(fibers=(a, b), bond_point_um=(pa + pb) / 2, gap_um=float(d[k]),
                              upper=0 if pa[2] > pb[2] else 1, reason="; ".join(reasons) or None)
