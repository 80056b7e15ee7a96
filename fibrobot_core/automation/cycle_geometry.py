"""The geometry of a grasp cycle (no devices moved here): where the grippers
wait, the stage turn that aligns a target, the grippers' points and tips, the
motion plan, and the parts of a target the verification looks at.  The
cycle's steps are in :mod:`fibrobot_core.automation.sequence`."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fibrobot_core.automation.motion import MotionChecker, MotionParams, Plan
from fibrobot_core.automation.targets import Candidate, project_to_view
from fibrobot_core.calibration.rotary_axis import rotate_about_axis
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.grasp.alignment import align_bond, alignment_angle_deg, assign_fiber_grippers
from fibrobot_core.stereo.curves import arc_length

#: the stage turn is refined within this many degrees of SPEC 6.5's, in steps of TURN_STEP_DEG
TURN_REFINE_DEG = 20.0
TURN_STEP_DEG = 0.5
#: weight (per degree) that prefers, among equally good turns, the one nearest SPEC 6.5's
TURN_TIE_BREAK_PER_DEG = 1e-3
#: the look-ahead refuses a turn that takes part of the target within this margin (px) of a view's edge
VIEW_MARGIN_PX = 10
#: the secondary fiber's far end (the part that moves when the bond breaks): its last µm of arc
FAR_END_UM = 150.0


def ready_positions(rig, frames, checker: MotionChecker, image_shape, params: MotionParams) -> dict[str, np.ndarray]:
    """Where each gripper waits between cycles: at the safe height, just
    outside the view on its own side (N north, S south, W west)."""
    side = {"N": (0, 1), "S": (3, 2), "W": (0, 3)}  # corner indices of the edge on that side
    out = {}
    for name in checker._to_common:
        if name not in side:
            continue
        corners = frames.field_on_glass(name, image_shape)
        centre = corners.mean(axis=0)
        a, b = side[name]
        edge = (corners[a] + corners[b]) / 2
        outward = (edge - centre) / np.linalg.norm(edge - centre)
        tip = edge + outward * params.ready_outside_field_um
        tip[2] = frames[name].glass_z_um + params.safe_height_um
        out[name] = frames.command_for_tip(name, tip)
    return out


def section_direction_deg(centerline_um: np.ndarray, point_um, half_um: float) -> float | None:
    """The direction (deg, in the glass plane) of the centerline over +-``half_um``
    of arc around the point nearest ``point_um``."""

    xy = centerline_um[:, :2]
    s = arc_length(xy)
    k = int(np.argmin(np.linalg.norm(xy - np.asarray(point_um)[:2], axis=1)))
    a, b = np.interp([s[k] - half_um, s[k] + half_um], s, np.arange(len(s)))
    p, q = (np.array([np.interp(i, np.arange(len(s)), xy[:, j]) for j in range(2)]) for i in (a, b))
    d = q - p
    if np.hypot(*d) < 1e-6:
        return None
    return float(np.degrees(np.arctan2(d[1], d[0])))


def stage_turn_deg(frames, params: MotionParams, kind: str, c: Candidate, points) -> float:
    """The stage turn.  SPEC 6.5 turns the line between N's and S's points
    along Y (a bond: the primary line, by the supplementary angle if W's
    point would land east).  The jaws, though, close across the sections
    they hold, which the rules let deviate from that line by up to their
    straightness tolerance; so the turn is then refined, within
    TURN_REFINE_DEG of SPEC 6.5's, to the one that brings the worst section
    nearest its jaws' perpendicular (N and S: along Y; W: along X)."""

    if kind == "bond":
        axis = frames["N"].rotary_axis
        if axis is None:
            raise BadInputError("a bond needs the calibrated rotary axis (its turn keeps W's point west)")
        base = align_bond(np.vstack(points[:2]), points[2], c.bond_point_um, axis).angle_deg
        sections = [(c.centerline_um, points[0], 90.0), (c.centerline_um, points[1], 90.0),
                    (c.secondary_um, points[2], 0.0)]
    else:
        base = alignment_angle_deg(points[0], points[1])
        sections = [(c.centerline_um, points[0], 90.0), (c.centerline_um, points[1], 90.0)]
    dirs = [(section_direction_deg(curve, p, params.section_half_um), want) for curve, p, want in sections]
    if any(d is None for d, _w in dirs):
        return base
    trial = base + np.arange(-TURN_REFINE_DEG, TURN_REFINE_DEG + 0.01, TURN_STEP_DEG)
    worst = np.max([np.abs((d + trial - want + 90.0) % 180.0 - 90.0) for d, want in dirs], axis=0)
    best = trial[int(np.argmin(worst + TURN_TIE_BREAK_PER_DEG * np.abs(trial - base)))]
    return float((best + 180.0) % 360.0 - 180.0)


def points_after_turn(frames, params: MotionParams, kind: str, c: Candidate) -> tuple[float, np.ndarray]:
    """The stage turn for the target and its grasp points after it (unturned without the calibrated axis)."""
    angle = stage_turn_deg(frames, params, kind, c, c.points_um)
    axis = frames["N"].rotary_axis
    if axis is None:
        return angle, np.vstack(c.points_um)

    return angle, rotate_about_axis(np.vstack(c.points_um), axis.centre_um, axis.direction, angle)


def plan_problem_before_turn(frames, checker: MotionChecker, params: MotionParams, kind: str, image_shape,
                             c: Candidate) -> str | None:
    """A cheap look ahead (with the calibrated rotary axis): after the turn the target
    must stay in view, and its grasp points be within reach, clear of each other's
    grippers.  What is wrong, or None."""
    axis = frames["N"].rotary_axis
    if axis is None:
        return None
    angle, after = points_after_turn(frames, params, kind, c)
    if image_shape is not None:

        whole = c.centerline_um if c.secondary_um is None else np.vstack([c.centerline_um, c.secondary_um])
        moved = rotate_about_axis(whole, axis.centre_um, axis.direction, angle)
        h, w = image_shape
        m = VIEW_MARGIN_PX
        for k in range(len(frames["N"].matrices)):
            uv = project_to_view(frames, "N", moved, k)
            if uv.min() < m or uv[:, 0].max() > w - 1 - m or uv[:, 1].max() > h - 1 - m:
                return f"the turn of {angle:.0f} degrees would take part of it out of view {k + 1}"
    try:
        tips = tips_in_own_frames(frames, params, assign_grippers(kind, after))
        current = checker.current_positions()
        for phase in make_plan(frames, checker, params, kind, tips).phases[:3]:
            checker.check(phase, current)
            current = {**current, **phase.targets}
    except FibrobotError as exc:
        return str(exc)
    return None


def rotated_candidate(c: Candidate, axis, turn_deg: float) -> Candidate:
    """The target where the calibrated rotary axis takes it by the turn."""

    def rot(x):
        return None if x is None else rotate_about_axis(np.atleast_2d(x), axis.centre_um, axis.direction, turn_deg)

    return replace(c, points_um=list(rot(np.vstack(c.points_um))), centerline_um=rot(c.centerline_um),
                   secondary_um=rot(c.secondary_um),
                   bond_point_um=None if c.bond_point_um is None else rot(c.bond_point_um)[0])


def assign_grippers(kind: str, points: np.ndarray) -> dict[str, np.ndarray]:
    """Grippers for points (the analysis frame, after the turn): N the northern
    of the pair (smaller y), S the other; a bond's third point is W's."""

    out = dict(assign_fiber_grippers(points[:2]))
    if kind == "bond":
        out["W"] = points[2]
    return out


def turn_points(frames, angle_deg: float, points) -> np.ndarray:
    """``points`` (µm, the analysis frame) after a stage turn of ``angle_deg``:
    about the calibrated rotary axis, or about the vertical through the
    points' mean without one."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    axis = frames["N"].rotary_axis
    centre, direction = (axis.centre_um, axis.direction) if axis is not None else (pts.mean(axis=0), (0.0, 0.0, 1.0))
    return rotate_about_axis(pts, centre, direction, angle_deg)


def grippers_for_turn(frames, params: MotionParams, kind: str, c: Candidate, points) -> dict[str, np.ndarray]:
    """The grippers of points seen before the stage turn, named by where the
    turn will put them (N the northern after it): a bond's supplementary turn
    swaps its primary points' north and south.  The values are the unturned
    points.  Named as they lie when the points give no turn (they coincide)."""
    pts = np.vstack(points)
    try:
        angle = stage_turn_deg(frames, params, kind, c, list(pts))
    except BadInputError:
        return assign_grippers(kind, pts)
    after = turn_points(frames, angle, pts)
    north_first = after[0, 1] <= after[1, 1]
    out = {"N": pts[0], "S": pts[1]} if north_first else {"N": pts[1], "S": pts[0]}
    if kind == "bond":
        out["W"] = pts[2]
    return out


def tips_in_own_frames(frames, params: MotionParams, points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each point in its gripper's own frame, at the jaw-bottom height: a
    little below the fiber's centerline and within a band above the glass."""
    tips = {}
    for g, point in points.items():
        own = frames.transfer(point, "N", g)[0]
        glass = frames[g].glass_z_um
        lo, hi = params.jaw_bottom_range_um
        above = float(np.clip(own[2] - glass - params.jaw_bottom_below_fiber_um, lo, hi))
        tips[g] = np.array([own[0], own[1], glass + above])
    return tips


def make_plan(frames, checker: MotionChecker, params: MotionParams, kind: str, tips: dict[str, np.ndarray]) -> Plan:
    """Approach at the safe height, descend, the final descent to the tips, then
    the lift (fibers) or W's pull (bonds)."""
    p = params
    plan = Plan()
    cmd = {g: frames.command_for_tip(g, t) for g, t in tips.items()}
    safe = {g: checker.glass_safe_position(g, c) for g, c in cmd.items()}
    plan.add("approach", safe, p.approach_speed_um_s)
    plan.add("descend", {g: c + np.array([0, 0, p.final_approach_um]) for g, c in cmd.items()},
             p.approach_speed_um_s)
    plan.add("final descent", cmd, p.final_speed_um_s)
    if kind == "bond":
        plan.add("pull", {"W": cmd["W"] - np.array([0.0, p.pull_um, 0.0])}, p.pull_speed_um_s)
    else:
        plan.add("lift", {g: c + np.array([0, 0, p.lift_um]) for g, c in cmd.items()}, p.approach_speed_um_s)
    return plan


def far_end_of_secondary(frames, c: Candidate, w_point) -> np.ndarray:
    """The last FAR_END_UM of the secondary fiber at the end away from W's point, in view 1 (px)."""

    sec = c.secondary_um
    if np.linalg.norm(sec[-1] - w_point) < np.linalg.norm(sec[0] - w_point):
        sec = sec[::-1]  # the far end last
    s = arc_length(sec[:, :2])
    return project_to_view(frames, "N", sec[s >= s[-1] - FAR_END_UM], 0)


def target_geometry(c: Candidate) -> dict:
    """The target's geometry as the cycle's result records it."""
    e = c.entry
    out = {"id": e["id"], "kind": c.kind, "length_um": round(float(c.length_um), 2),
           "width_um": round(float(c.width_um), 2), "curl": e.get("curl"),
           "centerline_um": np.round(c.centerline_um, 2).tolist()}
    if c.kind == "bond":
        out["bond_point_um"] = np.round(c.bond_point_um, 2).tolist()
        out["secondary_um"] = np.round(c.secondary_um, 2).tolist()
    return out
