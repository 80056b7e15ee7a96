"""The simulated rig's grasp judge (SPEC 8): would a commanded grasp hold?

It decides from the true geometry of the scene, checking in order and
naming the first condition that fails:

1. ``lateral``: the fiber's true centerline passes between the jaws at the
   commanded point: its distance from the point is below ``lateral_fraction``
   of the opening used;
2. ``height``: the jaw bottom is 0-40 µm above the glass and the fiber's true
   height lies within the jaws' height;
3. ``squeeze``: the jaws press on what lies between them: the opening they
   stopped at is at least ``min_squeeze_um`` below the fibers' extent across
   the jaws (from the simulated jaws' contact, not from what a driver
   reports; a jaw stopped short of the fiber holds nothing);
4. ``angle``: the fiber between the jaws runs within ``max_angle_deg`` of
   perpendicular to the closing direction;
5. ``other_fiber``: no other fiber lies between the jaws;
6. ``ending``: at least ``d_e_um`` of fiber beyond the grasp point toward the
   fiber's (nearer) end.

All numbers are assumptions of SPEC 8, hence parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.sim.scene import FiberScene


@dataclass(frozen=True)
class JudgeParams:
    lateral_fraction: float = 0.4
    jaw_bottom_range_um: tuple[float, float] = (0.0, 40.0)
    jaw_height_um: float = 250.0  # the jaws' thickness, vertically
    jaw_length_um: float = 200.0  # the grasping section along the fiber
    max_angle_deg: float = 30.0
    d_e_um: float = 100.0
    min_squeeze_um: float = 0.2  # the jaws pressed at least this far into the fibers' extent (assumed)

    @classmethod
    def for_gripper(cls, gripper) -> JudgeParams:
        """The judge for a profile's gripper (a :class:`~fibrobot_core.hardware.profile.GripperSpec`):
        Fibrobot I's SG-06-EX tips are 100 µm, Fibrobot II's SG-1730-M jaws 250 µm with a 200 µm grasping
        section along the fiber (the profile's ``grasp_length_um``)."""
        return cls(jaw_height_um=gripper.jaw_thickness_um, jaw_length_um=gripper.grasp_length_um)


@dataclass(frozen=True)
class GraspCommand:
    """Jaws centred at ``point_um`` (x, y, stage frame), closing along
    ``closing_deg`` (direction in the XY plane), opened to ``opening_um``,
    their bottom ``jaw_bottom_um`` above the glass."""

    point_um: tuple[float, float]
    closing_deg: float
    opening_um: float
    jaw_bottom_um: float
    # how far the jaws stopped inside the fibers' extent across them (µm; negative: short of it); None: not judged
    squeeze_um: float | None = None


@dataclass
class Verdict:
    holds: bool
    failed: str | None
    fiber: int | None
    measured: dict[str, float] = field(default_factory=dict)


def _arc(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


DEFAULT_JUDGE = JudgeParams()


def judge_grasp(scene: FiberScene, cmd: GraspCommand, params: JudgeParams = DEFAULT_JUDGE) -> Verdict:
    """The verdict on one grasp: the fiber nearest the commanded point is the one grasped."""
    p = np.asarray(cmd.point_um, dtype=np.float64)
    best = None
    for k, fiber in enumerate(scene.fibers):
        d = np.hypot(*(fiber.centerline_um[:, :2] - p).T)
        i = int(np.argmin(d))
        if best is None or d[i] < best[0]:
            best = (float(d[i]), k, i)
    if best is None:
        return Verdict(False, "lateral", None, {"lateral_um": float("inf")})
    lateral, k, i = best
    fiber = scene.fibers[k]
    line = fiber.centerline_um
    measured = {"lateral_um": lateral}

    if lateral >= params.lateral_fraction * cmd.opening_um:
        return Verdict(False, "lateral", k, measured)

    z_fiber = float(line[i, 2])
    lo, hi = params.jaw_bottom_range_um
    measured["jaw_bottom_um"] = cmd.jaw_bottom_um
    measured["fiber_height_um"] = z_fiber
    jaw_top = cmd.jaw_bottom_um + params.jaw_height_um
    if not lo <= cmd.jaw_bottom_um <= hi or not cmd.jaw_bottom_um <= z_fiber <= jaw_top:
        return Verdict(False, "height", k, measured)

    if cmd.squeeze_um is not None:
        measured["squeeze_um"] = cmd.squeeze_um
        if cmd.squeeze_um < params.min_squeeze_um:
            return Verdict(False, "squeeze", k, measured)

    j0, j1 = max(0, i - 3), min(len(line) - 1, i + 3)
    tangent = line[j1, :2] - line[j0, :2]
    closing = np.array([np.cos(np.radians(cmd.closing_deg)), np.sin(np.radians(cmd.closing_deg))])
    cosang = abs(float(tangent @ closing)) / max(float(np.linalg.norm(tangent)), 1e-12)
    deviation = abs(90.0 - float(np.degrees(np.arccos(np.clip(cosang, 0.0, 1.0)))))
    measured["angle_from_perpendicular_deg"] = deviation
    if deviation >= params.max_angle_deg:
        return Verdict(False, "angle", k, measured)

    along = np.array([-closing[1], closing[0]])
    for m, other in enumerate(scene.fibers):
        if m == k:
            continue
        rel = other.centerline_um[:, :2] - p
        inside = ((np.abs(rel @ closing) <= cmd.opening_um / 2) & (np.abs(rel @ along) <= params.jaw_length_um / 2)
                  & (other.centerline_um[:, 2] <= cmd.jaw_bottom_um + params.jaw_height_um))
        if inside.any():
            measured["other_fiber"] = float(m)
            return Verdict(False, "other_fiber", k, measured)

    s = _arc(line)
    ending = float(min(s[i], s[-1] - s[i]))
    measured["ending_um"] = ending
    if ending < params.d_e_um:
        return Verdict(False, "ending", k, measured)
    return Verdict(True, None, k, measured)
