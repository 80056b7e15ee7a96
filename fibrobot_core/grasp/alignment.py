"""Alignment and hand-off to the grippers (SPEC 6.5).

Fiber: turn the rotary stage so that the grasp-point line runs along the
common Y axis of grippers N and S.  Bond: the same for the primary line;
if the secondary point would then land east of the bond (W works from the
west), turn by the supplementary angle the other way.  The grasp points
after the turn are predicted with the calibrated rotary axis, and each is
handed to its gripper: transferred into that manipulator's frame through
the cameras (SPEC 2) and less the marker-to-tip offset, which gives the
position to command (the sensors read the designated dot, not the tip).

Angles are about the rotary axis's direction, positive as the stage turns
(the calibration orients the axis that way), in degrees within the stage's
limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.calibration.rotary_axis import rotate_about_axis
from fibrobot_core.calibration.triangulation import transfer_point
from fibrobot_core.errors import BadInputError


def _wrap(angle_deg: float, half_period: float = 90.0) -> float:
    """Into (-half_period, half_period]."""
    period = 2 * half_period
    a = (angle_deg + half_period) % period - half_period
    return half_period if a == -half_period else a


def alignment_angle_deg(p1_um, p2_um) -> float:
    """The smallest stage turn (deg, in (-90, 90]) that makes the line p1-p2
    (its XY) parallel to the Y axis."""
    d = np.asarray(p2_um, dtype=np.float64)[:2] - np.asarray(p1_um, dtype=np.float64)[:2]
    if np.hypot(*d) == 0:
        raise BadInputError("the two grasp points coincide: no line to align")
    alpha = np.degrees(np.arctan2(d[1], d[0]))
    return float(_wrap(90.0 - alpha))


@dataclass(frozen=True)
class Alignment:
    angle_deg: float  # the stage turn
    points_after_um: np.ndarray  # the grasp points where the turn puts them (same order as given)
    supplementary: bool  # a bond turned the long way round to keep the secondary point west


def align_fiber(points_um, axis) -> Alignment:
    """``points_um`` (2, 3) grasp points; ``axis`` a
    :class:`~fibrobot_core.calibration.rotary_axis.RotaryAxis` in the same frame."""
    pts = np.asarray(points_um, dtype=np.float64)
    angle = alignment_angle_deg(pts[0], pts[1])
    return Alignment(angle, rotate_about_axis(pts, axis.centre_um, axis.direction, angle), False)


def align_bond(primary_um, secondary_um, bond_point_um, axis) -> Alignment:
    """Primary grasp points (2, 3), the secondary point (3,), the bond point
    (3,): the turn, and all three points after it (primary, primary, secondary)."""
    pts = np.vstack([np.asarray(primary_um, dtype=np.float64), np.asarray(secondary_um, dtype=np.float64)[None]])
    angle = alignment_angle_deg(pts[0], pts[1])
    after = rotate_about_axis(np.vstack([pts, bond_point_um]), axis.centre_um, axis.direction, angle)
    supplementary = False
    if after[2, 0] > after[3, 0]:  # the secondary point east of the bond: W could not reach it
        angle = angle - 180.0 if angle > 0 else angle + 180.0
        after = rotate_about_axis(np.vstack([pts, bond_point_um]), axis.centre_um, axis.direction, angle)
        supplementary = True
    return Alignment(float(angle), after[:3], supplementary)


def assign_fiber_grippers(points_um) -> dict[str, np.ndarray]:
    """After alignment: N takes the northern point (smaller y), S the southern."""
    pts = np.asarray(points_um, dtype=np.float64)
    north, south = (pts[0], pts[1]) if pts[0, 1] <= pts[1, 1] else (pts[1], pts[0])
    return {"N": north, "S": south}


def hand_off(points_by_gripper: dict[str, np.ndarray], frame: str, calibrations: dict) -> dict[str, np.ndarray]:
    """The position to command each gripper's manipulator to (µm, its own
    frame) so that its jaw tip is at the point.  ``points_by_gripper`` are in
    manipulator ``frame``'s calibration frame; ``calibrations`` maps each
    manipulator to its stored calibration (matrices in the same camera order,
    and the marker-to-tip offset)."""
    if frame not in calibrations:
        raise BadInputError(f"no calibration of manipulator {frame}, whose frame the points are in")
    out = {}
    for name, point in points_by_gripper.items():
        cal = calibrations.get(name)
        if cal is None:
            raise BadInputError(f"no calibration of manipulator {name}: calibrate it before handing it a point")
        if cal.camera_names != calibrations[frame].camera_names:
            raise BadInputError(f"the calibrations of {frame} and {name} are of different cameras")
        offset = cal.marker_to_tip_um
        if offset is None:
            raise BadInputError(f"the calibration of {name} has no marker-to-tip offset: measure it first")
        p = np.asarray(point, dtype=np.float64)[None]
        src = calibrations[frame]  # with the radial distortions their matrices go with, if any
        in_own = p if name == frame else transfer_point(p, src.matrices, cal.matrices,
                                                        getattr(src, "distortions", None),
                                                        getattr(cal, "distortions", None))
        out[name] = in_own[0] - offset
    return out
