"""What the sequences grasp: candidates found in the current frames, with
their grasp points in the first manipulator's frame.

- wet fibers (Fibrobot I, one top camera): the 2D pipeline's wet grasp
  pairs, put on the glass plane at the fiber's half width;
- dry fibers and bonds (Fibrobot II): the stereo pair analysis, its 3D
  grasp points (with the jaws' clearance from every other object and debris
  particle measured on the glass).

Also here: finding the same target again after the stage has turned (by
the predicted turn when the rotary axis is calibrated, by its shape
otherwise), carrying points across the turn, and re-imaging checks (is a
fiber still lying where it was).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from fibrobot_core.analysis import analyze_image
from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.calibration.distortion import shifted, undistort_points
from fibrobot_core.calibration.triangulation import backproject_to_plane
from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo.curves import resample
from fibrobot_core.vision.illumination import FlatField

MODES = ("wet", "dry-fiber", "bond")


@dataclass
class Candidate:
    kind: str  # "fiber" or "bond"
    entry: dict  # the analysis's JSON object
    points_um: list[np.ndarray]  # grasp points in the analysis frame: fiber (2,) [a, b]; bond [p1, p2, secondary]
    centerline_um: np.ndarray  # fiber: its centerline; bond: the primary fiber's
    paths_px: list[np.ndarray]  # the object's 2D path in each view (bond: skeleton pixels)
    secondary_um: np.ndarray | None = None  # bond: the secondary fiber's centerline
    bond_point_um: np.ndarray | None = None
    width_um: float = 0.0
    length_um: float = 0.0

    @property
    def centroid_um(self) -> np.ndarray:
        return self.centerline_um.mean(axis=0)


@dataclass
class Detection:
    candidates: list[Candidate]
    objects: int  # objects of the mode's class seen (fibers or bonds)
    rejected: list[dict] = field(default_factory=list)  # {"id", "reason"} of the others
    um_per_px: float = 0.0
    # objects whose 3D result is flagged because they run along the epipolar lines, with
    # the stage turn that would show them better: (entry, turn_deg, centroid_um)
    flagged: list[tuple[dict, float, np.ndarray]] = field(default_factory=list)
    seen_at: list[np.ndarray] = field(default_factory=list)  # every object's centre (fiber) or bond point, µm


def pixel_size_on_glass(P: np.ndarray, image_shape, glass_z_um: float) -> float:
    """The footprint on the glass of a pixel step along u at the image centre, µm."""
    return pixel_steps_on_glass(P, image_shape, glass_z_um)[0]


def pixel_steps_on_glass(P: np.ndarray, image_shape, glass_z_um: float) -> tuple[float, float]:
    """The footprints on the glass of a pixel step along u and along v at the image centre, µm
    (a tilted camera's is longer across its tilt axis by 1 / cos(tilt))."""
    h, w = image_shape
    c = np.array([[(w - 1) / 2, (h - 1) / 2], [(w - 1) / 2 + 100.0, (h - 1) / 2], [(w - 1) / 2, (h - 1) / 2 + 100.0]])
    pts = backproject_to_plane(P, c, glass_z_um)
    return float(np.linalg.norm(pts[1] - pts[0]) / 100.0), float(np.linalg.norm(pts[2] - pts[0]) / 100.0)


def crop_around(images, frames, frame: str, points_um, margin_px: int = 120):
    """Each view cut down to the projection of ``points_um`` plus a margin:
    (crops, corners (u0, v0) per view)."""
    crops, corners = [], []
    for k, image in enumerate(images):
        uv = frames[frame].project(k, points_um)
        h, w = image.shape
        u0, v0 = np.maximum(np.floor(uv.min(axis=0)).astype(int) - margin_px, 0)
        u1, v1 = np.minimum(np.ceil(uv.max(axis=0)).astype(int) + margin_px + 1, [w, h])
        crops.append(image[v0:v1, u0:u1])
        corners.append((int(u0), int(v0)))
    return crops, corners


def _shift(P: np.ndarray, corner) -> np.ndarray:
    """The matrix of a crop starting at pixel ``corner`` (u0, v0)."""
    T = np.array([[1.0, 0.0, -corner[0]], [0.0, 1.0, -corner[1]], [0.0, 0.0, 1.0]])
    return T @ P


def crop_flat_fields(flat_fields, images, corners):
    """The flat fields cut as ``images`` were, crops starting at ``corners`` (u0, v0)."""
    if flat_fields is None or corners is None:
        return flat_fields
    return [FlatField(dark=ff.dark[v0:v0 + im.shape[0], u0:u0 + im.shape[1]],
                      backlight=ff.backlight[v0:v0 + im.shape[0], u0:u0 + im.shape[1]])
            for ff, im, (u0, v0) in zip(flat_fields, images, corners)]


def detect(images, frames, mode: str, *, frame: str = "N", params=None, corners=None,
           flat_fields=None, significant_bits=None) -> Detection:
    """Graspable candidates of ``mode`` in ``images`` (one per camera, the
    calibration's order); the points are in ``frame``'s coordinates.
    ``corners``: the images are crops starting at these pixels (u0, v0).
    ``flat_fields``: each camera's FlatField of the whole frame (the imaging
    profile's; used when the illumination method is "flat-field")."""
    if mode not in MODES:
        raise BadInputError(f"mode must be one of {', '.join(MODES)}; got {mode!r}")
    f = frames[frame]
    matrices = list(f.matrices) if corners is None else [_shift(P, c) for P, c in zip(f.matrices, corners)]
    distortions = [f.distortion(k) if corners is None else shifted(f.distortion(k), corners[k])
                   for k in range(len(f.matrices))]
    flat_fields = crop_flat_fields(flat_fields, images, corners)
    if mode == "wet":
        return _detect_wet(images[0], frames, frame, params, matrices[0],
                           None if flat_fields is None else flat_fields[0],
                           None if significant_bits is None else significant_bits[0], distortions[0])
    if len(images) < 2 or len(f.matrices) < 2:
        raise BadInputError(f"{mode} needs two calibrated camera views")
    res = analyze_pair(images[:2], matrices[:2], mode=mode, params=params, glass_z_um=f.glass_z_um,
                       flat_fields=None if flat_fields is None else flat_fields[:2],
                       significant_bits=None if significant_bits is None else significant_bits[:2],
                       distortions=distortions[:2])
    kind = "fiber" if mode == "dry-fiber" else "bond"
    out, rejected, seen, flagged, seen_at = [], [], 0, [], []
    for e in res["objects"]:
        if e["class"] != kind:
            continue
        seen += 1
        where = e.get("bond_point_um") if kind == "bond" else e.get("centerline_um")
        if where is not None:
            seen_at.append(np.atleast_2d(np.asarray(where, dtype=float)).mean(axis=0))
        grasp = e.get("grasp") or {}
        if e.get("reason") is not None or not grasp.get("graspable"):
            rejected.append({"id": e["id"], "reason": e.get("reason") or "not graspable"})
            turn = _better_view_turn(e) if "epipolar" in (e.get("reason") or "") else None
            if turn is not None:
                out_c = np.asarray(e["centerline_um"]) if kind == "fiber" else np.asarray(e["bond_point_um"])[None]
                flagged.append((e, turn, out_c.mean(axis=0)))
            continue
        corr = np.asarray(e["correspondences"]) if kind == "fiber" else None
        if kind == "fiber":
            pts = [np.asarray(p) for p in grasp["grasp_points_3d_um"]]
            c = np.asarray(e["centerline_um"])
            paths = [corr[:, 0], corr[:, 1]] if corners is None else [corr[:, 0] + corners[0], corr[:, 1] + corners[1]]
            out.append(Candidate("fiber", e, pts, c, paths, width_um=e["width_um"], length_um=e["length_um"]))
        else:
            primary = grasp["primary"]
            fibers = [np.asarray(fb["centerline_um"]) for fb in e["fibers"]]
            pts = [np.asarray(p) for p in grasp["primary_points_um"]] + [np.asarray(grasp["secondary_point_um"])]
            paths = [np.asarray(fb["correspondences"])[:, 0] for fb in e["fibers"]]
            out.append(Candidate("bond", e, pts, fibers[primary], paths, secondary_um=fibers[1 - primary],
                                 bond_point_um=np.asarray(e["bond_point_um"]), width_um=e["width_um"],
                                 length_um=e["length_um"]))
    return Detection(out, seen, rejected, float(res["um_per_px"][0]), flagged, seen_at)


def _direction_deg(c: np.ndarray) -> float:
    d = c[-1, :2] - c[0, :2]
    return float(np.degrees(np.arctan2(d[1], d[0])))


def _better_view_turn(entry: dict) -> float | None:
    """The stage turn (deg, in (-90, 90]) that takes an object away from the
    epipolar direction (the image rows, x): a fiber to run along y; a bond to
    have the bisector of its fibers' crossing along y, both fibers then at
    least 45 degrees off the rows."""
    try:
        if "fibers" in entry:
            a, b = (_direction_deg(np.asarray(f["centerline_um"])) for f in entry["fibers"])
            if abs(((a - b) + 90.0) % 180.0 - 90.0) > 90.0 - 1e-9:
                return None
            diff = ((b - a) + 90.0) % 180.0 - 90.0  # b relative to a, as lines
            direction = a + diff / 2
        else:
            direction = _direction_deg(np.asarray(entry["centerline_um"]))
    except (KeyError, IndexError, ValueError):
        return None
    return float(((90.0 - direction) + 90.0) % 180.0 - 90.0)


def _detect_wet(image, frames, frame, params, P, flat_field=None, significant_bits=None,
                distortion=None) -> Detection:
    f = frames[frame]
    um_per_px = pixel_size_on_glass(P, image.shape, f.glass_z_um)
    result = analyze_image(image, um_per_px=um_per_px, params=params, mode="wet", flat_field=flat_field,
                           significant_bits=significant_bits)
    out, rejected, seen = [], [], 0
    for o in result.objects:
        if o.object_class != "fiber":
            continue
        seen += 1
        g = o.wet_grasp
        if g is None or not g.graspable:
            rejected.append({"id": o.id, "reason": o.reason if g is None else f"not graspable: {g.failed_rule}"})
            continue
        height = o.width_um / 2  # a wet fiber lies on the glass
        pts = backproject_to_plane(P, undistort_points(distortion, np.asarray(g.grasp_points_px, dtype=float)),
                                   f.glass_z_um + height)
        c = backproject_to_plane(P, undistort_points(distortion, o.path_px.astype(float)), f.glass_z_um + height)
        out.append(Candidate("fiber", o.to_dict(), [pts[0], pts[1]], c, [o.path_px.astype(float)],
                             width_um=o.width_um, length_um=o.length_um))
    return Detection(out, seen, rejected, um_per_px)


# -- across the stage turn ----------------------------------------------------
def rigid_fit_2d(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Rotation R (2x2) and translation t with dst ~ src @ R.T + t (Kabsch), and the RMS residual."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    H = (src - cs).T @ (dst - cd)
    U, _S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, d]) @ U.T
    t = cd - cs @ R.T
    rms = float(np.sqrt(np.mean(np.sum((src @ R.T + t - dst) ** 2, axis=1))))
    return R, t, rms


def curve_transform(before_um: np.ndarray, after_um: np.ndarray, n: int = 60):
    """The glass-plane rigid motion that took a centerline from ``before`` to
    ``after`` (either may run the other way): (R, t, rms)."""
    a = resample(before_um[:, :2], max(1.0, _length(before_um) / n))
    b = resample(after_um[:, :2], max(1.0, _length(after_um) / n))
    k = min(len(a), len(b))
    a = a[np.linspace(0, len(a) - 1, k).astype(int)]
    best = None
    for bb in (b, b[::-1]):
        bb = bb[np.linspace(0, len(bb) - 1, k).astype(int)]
        fit = rigid_fit_2d(a, bb)
        if best is None or fit[2] < best[2]:
            best = fit
    return best


def _length(c: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(c[:, :2], axis=0), axis=1)))


def find_again(before: Candidate, detection: Detection, angle_deg: float, *, predicted_centroid_um=None,
               max_length_change: float = 0.08, max_offset_um: float = 200.0) -> Candidate | None:
    """The candidate of ``detection`` that is ``before`` after a stage turn of
    ``angle_deg``: the same kind and length (within ``max_length_change``),
    turned by the angle, and (when given) near the predicted centroid."""
    best = None
    for c in detection.candidates:
        if c.kind != before.kind or abs(c.length_um - before.length_um) > max_length_change * before.length_um:
            continue
        R, t, rms = curve_transform(before.centerline_um, c.centerline_um)
        turned = np.degrees(np.arctan2(R[1, 0], R[0, 0]))
        dev = abs((turned - angle_deg + 180.0) % 360.0 - 180.0)
        if dev > 10.0 or rms > 50.0:
            continue
        cost = rms + dev
        if predicted_centroid_um is not None:
            off = float(np.linalg.norm(c.centroid_um[:2] - np.asarray(predicted_centroid_um)[:2]))
            if off > max_offset_um:
                continue
            cost += off
        if best is None or cost < best[0]:
            best = (cost, c)
    return None if best is None else best[1]


def carry_points(points_um, before: Candidate, after: Candidate, *, off_curve_um: float = 30.0) -> list[np.ndarray]:
    """Points on ``before`` (e.g. the operator's overrides) moved with the fiber
    to ``after`` and snapped onto its centerline (3D); a point that was not on
    the fiber (forced there) is only moved."""
    R, t, _ = curve_transform(before.centerline_um, after.centerline_um)
    out = []
    for i, p in enumerate(points_um):
        xy = np.asarray(p, dtype=float)[:2] @ R.T + t
        c = after.secondary_um if (after.kind == "bond" and i == 2) else after.centerline_um  # W's is on the secondary
        was = before.secondary_um if (before.kind == "bond" and i == 2) else before.centerline_um
        if np.min(np.linalg.norm(was - np.asarray(p), axis=1)) > off_curve_um:  # a forced point off the fiber
            out.append(np.array([xy[0], xy[1], float(p[2])]))  # stays where it was put, turned with the stage
            continue
        k = int(np.argmin(np.linalg.norm(c[:, :2] - xy, axis=1)))
        out.append(c[k].copy())
    return out


# -- re-imaging checks ----------------------------------------------------------
def share_still_lying(before: np.ndarray, after: np.ndarray, path_px: np.ndarray, *, radius_px: int = 2) -> float:
    """Share of ``path_px`` (u, v) where the fiber that was bright in ``before``
    is still bright in ``after`` (above halfway between the local background
    and its brightness before)."""
    pts = np.round(np.asarray(path_px, dtype=float)).astype(int)
    h, w = before.shape
    inside = (pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)
    pts = pts[inside]
    if len(pts) == 0:
        return 0.0
    u0, v0 = np.maximum(pts.min(axis=0) - 40, 0)
    u1, v1 = np.minimum(pts.max(axis=0) + 41, [w, h])
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    b = cv2.dilate(before[v0:v1, u0:u1], k)
    a = cv2.dilate(after[v0:v1, u0:u1], k)
    background = float(np.median(before[v0:v1, u0:u1]))
    fiber = b[pts[:, 1] - v0, pts[:, 0] - u0].astype(float)
    now = a[pts[:, 1] - v0, pts[:, 0] - u0].astype(float)
    bright = fiber > background + 10.0
    if not bright.any():
        return 0.0
    return float(np.mean(now[bright] >= (background + fiber[bright]) / 2))


def project_to_view(frames, frame: str, points_um, camera: int = 0) -> np.ndarray:
    """Where camera ``camera``'s frames show points of ``frame`` (its radial distortion included)."""
    return frames[frame].project(camera, points_um)
