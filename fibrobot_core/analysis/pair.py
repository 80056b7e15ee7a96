"""Analysis of a stereo image pair (SPEC 6): the 2D pipeline in both views,
objects paired between the views by epipolar consistency, each pair
reconstructed in 3D (fibers and bonds), dry-fiber grasp points with the
stage turn that aligns them, and the points handed to each gripper's frame
when the calibrations of the grippers are at hand.

Pairing: a view-1 object and a view-2 object of the same class are the same
object when the median epipolar distance between their skeletons (both
ways) is below ``max_pair_px`` and each is the other's best match by
centroid distance plus ``EPIPOLAR_WEIGHT`` times that epipolar distance:
the epipolar lines of the tilted views run along the rows, so the epipolar
test alone cannot tell apart objects side by side; their positions can
(the two views look at the same field and differ only by the parallax of
height, tens of pixels).  Anything
left over carries its reason ("seen in one view only", "cut by the image
border", ...) instead of a 3D curve.

With each view's radial distortion (``distortions``, the calibration's when
it applied one), the objects' pixels are undistorted before they meet the
matrices (pairing, reconstruction, the obstacles on the glass); the
correspondences reported are the frames' own pixels again.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fibrobot_core.analysis.image import analyze_image
from fibrobot_core.calibration.distortion import RadialModel, distort_points, undistort_points
from fibrobot_core.calibration.rotary_axis import RotaryAxis
from fibrobot_core.calibration.triangulation import backproject_to_plane
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.grasp.alignment import (
    align_bond,
    align_fiber,
    alignment_angle_deg,
    assign_fiber_grippers,
    hand_off,
)
from fibrobot_core.grasp.bond import inspect_bond
from fibrobot_core.grasp.dry import inspect_dry_fiber
from fibrobot_core.grasp.rules import RuleResult
from fibrobot_core.stereo.bond import BondSplit, reconstruct_bond, split_bond
from fibrobot_core.stereo.curves import resample
from fibrobot_core.stereo.epipolar import fundamental_matrix
from fibrobot_core.stereo.reconstruct import reconstruct_curve

MAX_PAIR_PX = 4.0
EPIPOLAR_WEIGHT = 20.0  # px of centroid distance per px of epipolar distance


def pixel_size_at_centre(P: np.ndarray, image_shape: tuple[int, int]) -> float:
    """µm per pixel at the image centre on the plane z = 0 of the matrix's frame."""
    h, w = image_shape
    c = np.array([[(w - 1) / 2, (h - 1) / 2], [(w - 1) / 2 + 100.0, (h - 1) / 2]])
    pts = backproject_to_plane(P, c, 0.0)
    return float(np.linalg.norm(pts[1] - pts[0]) / 100.0)


def _object_points(obj, distortion: RadialModel | None = None) -> np.ndarray:
    """The object's path (fiber) or skeleton pixels (bond), undistorted by ``distortion``."""
    if obj.object_class == "fiber":
        return undistort_points(distortion, obj.path_px.astype(float))
    rows, cols = np.nonzero(obj.skeleton)
    return undistort_points(distortion, np.column_stack([cols + obj.bbox_px[0], rows + obj.bbox_px[1]]).astype(float))


def _epipolar_score(F: np.ndarray, a: np.ndarray, b: np.ndarray, *, ordered: bool = True) -> float:
    """Median distance (px) of b's points from the epipolar lines of a's points
    (each a-point's line to its nearest b-point).  ``ordered``: ``a`` is a path
    (resampled every 4 px); else a set of pixels (thinned out)."""
    a = resample(a, 4.0) if ordered and len(a) > 1 else a[:: max(1, len(a) // 400)]
    b = b[:: max(1, len(b) // 400)]
    lines = np.column_stack([a, np.ones(len(a))]) @ F.T
    lines /= np.hypot(lines[:, 0], lines[:, 1])[:, None] + 1e-300
    d = np.abs(lines @ np.column_stack([b, np.ones(len(b))]).T)  # (Na, Nb)
    return float(np.median(d.min(axis=1)))


def pair_objects(P1, P2, objects1, objects2, *, max_pair_px: float = MAX_PAIR_PX,
                 distortions=(None, None)) -> list[tuple[int, int]]:
    """Index pairs (i, j) of objects1 / objects2 that are the same object."""
    F = fundamental_matrix(P1, P2)
    candidates = ("fiber", "bond")
    cost = np.full((len(objects1), len(objects2)), np.inf)
    points2 = [_object_points(b, distortions[1]) for b in objects2]
    for i, a in enumerate(objects1):
        if a.object_class not in candidates:
            continue
        pa = _object_points(a, distortions[0])
        for j, b in enumerate(objects2):
            if b.object_class != a.object_class:
                continue
            pb = points2[j]
            ordered = a.object_class == "fiber"
            epi = max(_epipolar_score(F, pa, pb, ordered=ordered), _epipolar_score(F.T, pb, pa, ordered=ordered))
            if epi <= max_pair_px:
                cost[i, j] = np.linalg.norm(pa.mean(axis=0) - pb.mean(axis=0)) + EPIPOLAR_WEIGHT * epi
    pairs = []
    for i in range(len(objects1)):
        if not np.isfinite(cost[i]).any():
            continue
        j = int(np.argmin(cost[i]))
        if int(np.argmin(cost[:, j])) == i:
            pairs.append((i, j))
    return pairs


def _obstacle_points(result, P, glass_z_um: float, distortion=None) -> list[tuple[int, np.ndarray]]:
    """Each view-1 object's and debris particle's pixels (its mask, thinned out)
    on the glass plane: (object id, (N, 2) XY µm); debris ids are negative."""
    out = []
    for o in list(result.objects) + list(result.debris):
        rows, cols = np.nonzero(o.mask)
        keep = slice(None, None, max(1, len(rows) // 400))
        uv = np.column_stack([cols[keep] + o.bbox_px[0], rows[keep] + o.bbox_px[1]]).astype(float)
        if len(uv):
            out.append((o.id, backproject_to_plane(P, undistort_points(distortion, uv), glass_z_um)[:, :2]))
    return out


def _clearance_from(obstacles, own_id: int):
    """``clearance_at(xy)``: the distance (µm, in the glass plane) to the nearest
    pixel of any other object or particle, seen from view 1 (a lifted object's
    pixels land up to its height x tan 15 degrees off: the clearance rule's
    margin covers that)."""
    pts = [xy for oid, xy in obstacles if oid != own_id]
    if not pts:
        return lambda point: float("inf")
    tree = cKDTree(np.vstack(pts))
    return lambda point: float(tree.query(np.asarray(point, dtype=float)[:2])[0])


def analyze_pair(images, matrices, *, mode: str, params=None, calibrations: dict | None = None,
                 frame: str = "N", glass_z_um: float = 0.0, flat_fields=None, significant_bits=None,
                 distortions=None) -> dict:
    """One stereo pair's JSON entry: ``{"objects": [...]}`` (see the README).

    ``matrices``: [P1, P2] in the chosen frame; ``calibrations``: stored
    calibrations by manipulator, for the hand-off (optional); ``glass_z_um``:
    the glass's height in the matrices' frame (where the jaws' clearance from
    other objects and debris is measured); ``flat_fields``: each view's
    FlatField (used when the illumination method is "flat-field"); ``significant_bits``: each
    view's, from its camera's pixel format; ``distortions``: each view's
    radial distortion the matrices go with (None: none)."""
    P1, P2 = (np.asarray(P, dtype=np.float64) for P in matrices)
    d = tuple(distortions) if distortions is not None else (None, None)
    results = []
    for k, (image, P) in enumerate(zip(images, (P1, P2))):
        um_per_px = pixel_size_at_centre(P, image.shape)
        results.append(analyze_image(image, um_per_px=um_per_px, params=params, mode=mode,
                                     flat_field=None if flat_fields is None else flat_fields[k],
                                     significant_bits=None if significant_bits is None else significant_bits[k]))
    objs1, objs2 = results[0].objects, results[1].objects
    pairs = pair_objects(P1, P2, objs1, objs2, distortions=d)
    paired1 = {i for i, _ in pairs}
    obstacles = _obstacle_points(results[0], P1, glass_z_um, d[0])
    out = []
    for i, j in pairs:
        a, b = objs1[i], objs2[j]
        entry = {**a.to_dict(), "view2_id": b.id, "reason": None}
        if a.touches_border or b.touches_border:
            entry["reason"] = f"cut by the image border in view {1 if a.touches_border else 2}: its ends are unknown"
        elif a.object_class == "fiber":
            entry.update(_fiber_entry(P1, P2, a, b, mode, calibrations, frame, _clearance_from(obstacles, a.id), d))
        else:
            entry.update(_bond_entry(P1, P2, a, b, calibrations, frame, d, _clearance_from(obstacles, a.id)))
        out.append(entry)
    for i, a in enumerate(objs1):
        if i not in paired1 and a.object_class in ("fiber", "bond"):
            out.append({**a.to_dict(), "view2_id": None, "reason": "seen in one view only (no object in view 2 "
                                                                    "lies on its epipolar lines)"})
    return {"objects": out, "view_objects": [len(objs1), len(objs2)],
            "um_per_px": [results[0].um_per_px, results[1].um_per_px]}


def _curve_keys(rec, distortions=(None, None)) -> dict:
    """The reconstruction's keys; its correspondences in the frames' own (seen) pixels."""
    corr = np.asarray(rec.correspondences, dtype=float)
    if len(corr) and any(m is not None for m in distortions):
        corr = np.stack([distort_points(distortions[0], corr[:, 0]), distort_points(distortions[1], corr[:, 1])],
                        axis=1)
    return {"centerline_um": np.round(rec.centerline_um, 3).tolist(),
            "uncertainty_um": np.round(rec.uncertainty_um, 3).tolist(), "method": rec.method,
            "correspondences": np.round(corr, 2).tolist()}


def _ideal_split(split: BondSplit, distortion) -> BondSplit:
    if distortion is None:
        return split
    return BondSplit(centre_px=undistort_points(distortion, split.centre_px),
                     fibers_px=tuple(undistort_points(distortion, f) for f in split.fibers_px),
                     arm_angles_deg=split.arm_angles_deg)


def _fiber_entry(P1, P2, a, b, mode, calibrations, frame, clearance_at=None, distortions=(None, None)) -> dict:
    try:
        rec = reconstruct_curve(P1, P2, _object_points(a, distortions[0]), _object_points(b, distortions[1]))
    except BadInputError as exc:
        return {"reason": str(exc)}
    entry = {**_curve_keys(rec, distortions), "reason": rec.reason}
    if rec.reason is not None or mode != "dry-fiber":
        return entry
    decision = inspect_dry_fiber(rec, clearance_at=clearance_at)
    entry["grasp"] = decision.to_dict()
    if not decision.graspable:
        entry["reason"] = f"not graspable: {decision.failed_rule}"
        return entry
    entry["alignment_deg"] = round(alignment_angle_deg(*decision.grasp_points_um), 3)
    points = {k: np.round(v, 3).tolist() for k, v in assign_fiber_grippers(decision.grasp_points_um).items()}
    entry["grasp_points_um"] = points  # in the matrices' frame, before the turn
    axis = _rotary_axis(calibrations, frame)
    if axis is not None:
        _hand_off_into(entry, assign_fiber_grippers(align_fiber(decision.grasp_points_um, axis).points_after_um),
                       frame, calibrations)
    return entry


def _bond_entry(P1, P2, a, b, calibrations=None, frame="N", distortions=(None, None), clearance_at=None) -> dict:
    try:
        rec = reconstruct_bond(P1, P2, _ideal_split(split_bond(a), distortions[0]),
                               _ideal_split(split_bond(b), distortions[1]))
    except BadInputError as exc:
        return {"reason": str(exc)}
    entry = {"fibers": [_curve_keys(f, distortions) for f in rec.fibers],
             "bond_point_um": np.round(rec.bond_point_um, 3).tolist(),
             "upper_fiber": rec.upper, "reason": rec.reason}
    if rec.reason is not None and any(f.matched_share < 0.8 or f.residual_px > 1.0 for f in rec.fibers):
        return entry  # the views do not agree: nothing here is to be trusted
    decision = inspect_bond((rec.fibers[0].centerline_um, rec.fibers[1].centerline_um), rec.bond_point_um,
                            clearance_at=clearance_at)
    if decision.graspable:
        # a fiber of a bond is rarely certain all along (curly fibers have stretches along the
        # epipolar lines); what the grippers need is certainty where they close and at the bond
        certainty = _bond_certainty(rec, decision)
        decision.rules.append(certainty)
        if not certainty.passed:
            decision.graspable, decision.failed_rule = False, "certainty"
    entry["grasp"] = decision.to_dict()
    if not decision.graspable:
        entry["reason"] = f"not graspable: {decision.failed_rule}" + (f" ({rec.reason})" if rec.reason else "")
        return entry
    if rec.reason is not None:
        entry["reconstruction_note"] = rec.reason
        entry["reason"] = None  # certain where it matters: at the three grasp points and the bond
    points = {**assign_fiber_grippers(decision.primary_points_um), "W": decision.secondary_point_um}
    entry["grasp_points_um"] = {k: np.round(v, 3).tolist() for k, v in points.items()}
    axis = _rotary_axis(calibrations, frame)
    if axis is not None:
        al = align_bond(decision.primary_points_um, decision.secondary_point_um, rec.bond_point_um, axis)
        entry["alignment_deg"] = round(al.angle_deg, 3)
        after = {**assign_fiber_grippers(al.points_after_um[:2]), "W": al.points_after_um[2]}
        _hand_off_into(entry, after, frame, calibrations)
    return entry


MAX_GRASP_UNCERTAINTY_UM = 15.0  # as DryGraspParams.max_uncertainty_um


def _bond_certainty(rec, decision):
    """The reconstruction's largest uncertainty at the bond's grasp points and
    its bond point (each the nearest centerline point of the fiber it is on)."""
    primary, secondary = rec.fibers[decision.primary], rec.fibers[1 - decision.primary]
    worst = 0.0
    for fiber, points in ((primary, list(decision.primary_points_um) + [rec.bond_point_um]),
                          (secondary, [decision.secondary_point_um, rec.bond_point_um])):
        for p in points:
            k = int(np.argmin(np.linalg.norm(fiber.centerline_um - np.asarray(p), axis=1)))
            worst = max(worst, float(fiber.uncertainty_um[k]))
    return RuleResult("certainty", worst <= MAX_GRASP_UNCERTAINTY_UM, worst, "µm", MAX_GRASP_UNCERTAINTY_UM,
                      at_least=False)


def _rotary_axis(calibrations, frame):
    cal = (calibrations or {}).get(frame)
    axis = None if cal is None else cal.document.get("rotary_axis")
    if not axis:
        return None
    return RotaryAxis(centre_um=tuple(axis["centre_um"]), direction=tuple(axis["direction"]), radius_um=0.0,
                      rms_um=0.0, angles_deg=())


def _hand_off_into(entry: dict, points: dict, frame: str, calibrations: dict) -> None:
    try:
        commands = hand_off(points, frame, calibrations)
    except FibrobotError as exc:
        entry["hand_off_error"] = str(exc)
        return
    entry["grasp_points_um"] = {k: np.round(v, 3).tolist() for k, v in commands.items()}
    entry["grasp_points_frame"] = "each gripper's own, after the turn, marker-to-tip offset applied"
