"""Motion plans for the grippers, checked before anything moves.

A plan is a list of phases; in a phase some grippers move at once, each
manipulator's three axes at one speed (as the MCS moves them: each axis
on its own, so the path is not a straight line; the check follows the
axes as they really move).  Before a phase runs, every gripper's path is
sampled (every ``sample_um``) and refused when:

- a target is outside an axis's soft limits or inside a keep-out zone of
  the rig profile (:meth:`Manipulator.check`), or any sample of the path
  is inside a keep-out zone;
- the jaw's tip would go below the glass (``min_tip_above_glass_um``);
- two grippers' bodies would meet: each is a capsule in the glass plane
  from its tip back along its manipulator's -y axis (``body_length_um``,
  half-width ``body_radius_um``), all in one common frame; the moving
  grippers are sampled at the same moments, the others stand where they are.

``retract_to_safe_state`` is what every fault and abort ends in: stop every
axis, then raise each manipulator's tip to the safe height, straight up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.errors import FibrobotError, LimitError, ParameterError
from fibrobot_core.params import param


class PlanRefused(LimitError):
    """A motion would break a safety rule; nothing was moved."""


@dataclass(frozen=True)
class MotionParams:
    """How a cycle moves the grippers (SPEC 6.5, 8): speeds, heights, the lift and the pull, and the
    geometry the motion check uses.  The ``[motion]`` table of a parameter file."""

    approach_speed_um_s: float = param(1000.0, unit="µm/s", min=1.0, max=5000.0,
                                       doc="approach speed (SPEC 8: 1 mm/s)")
    final_speed_um_s: float = param(100.0, unit="µm/s", min=1.0, max=5000.0,
                                    doc="speed of the final descent onto the fiber (SPEC 8: 0.1 mm/s)")
    final_approach_um: float = param(100.0, unit="µm", min=0.0, max=2000.0,
                                     doc="length of the final descent at final_speed (SPEC 8: the last 100 µm)")
    safe_height_um: float = param(1000.0, unit="µm", min=50.0, max=10000.0,
                                  doc="tip above the glass while travelling to a target (SPEC 8)")
    clear_height_um: float = param(300.0, unit="µm", min=0.0, max=5000.0,
                                   doc="leaving a target: straight up this far (above any lifted fiber), then on")
    lift_um: float = param(300.0, unit="µm", min=0.0, max=5000.0, doc="how far a grasped fiber is raised")
    lift_speed_um_s: float = param(1000.0, unit="µm/s", min=1.0, max=5000.0,
                                   doc="the lift's speed (as the approach: SPEC 8's 1 mm/s; our choice)")
    pull_um: float = param(300.0, unit="µm", min=0.0, max=5000.0,
                           doc="how far W pulls the secondary fiber of a bond")
    pull_speed_um_s: float = param(200.0, unit="µm/s", min=1.0, max=5000.0, doc="W's pulling speed")
    pull_direction_deg: float = param(
        0.0, unit="deg", min=-90.0, max=90.0,
        doc="W's pull in the glass plane: 0 straight back along W's own -y (away from the bond, toward W's side); "
            "positive turns it toward W's +x",
    )
    ready_outside_field_um: float = param(100.0, unit="µm", min=0.0, max=5000.0,
                                          doc="the waiting position: this far outside the view, on its own side")
    opening_um: float = param(250.0, unit="µm", min=10.0, max=1000.0,
                              doc="the jaws' opening for the approach (SG-1730-M: 0-1000 µm)")
    section_half_um: float = param(100.0, unit="µm", min=1.0, max=2500.0,
                                   doc="half the grasping section the stage turn aligns "
                                       "(SPEC 8: 200 µm along the fiber)")
    jaw_bottom_below_fiber_um: float = param(8.0, unit="µm", min=0.0, max=200.0,
                                             doc="the jaw bottom this much below the fiber's centerline")
    jaw_bottom_min_um: float = param(5.0, unit="µm", min=0.0, max=500.0,
                                     doc="... but at least this high above the glass")
    jaw_bottom_max_um: float = param(20.0, unit="µm", min=0.0, max=500.0, doc="... and at most this high")
    min_tip_above_glass_um: float = param(0.0, unit="µm", min=-50.0, max=1000.0,
                                          doc="the motion check refuses a path with the tip lower than this")
    body_radius_um: float = param(150.0, unit="µm", min=0.0, max=5000.0,
                                  doc="half-width of a gripper's body in the glass plane (the collision check)")
    body_length_um: float = param(4000.0, unit="µm", min=0.0, max=50000.0,
                                  doc="length of a gripper's body back from its tip (the collision check)")
    sample_um: float = param(50.0, unit="µm", min=1.0, max=1000.0,
                             doc="the motion check samples each path this often")

    def check(self) -> None:
        if self.jaw_bottom_min_um > self.jaw_bottom_max_um:
            raise ParameterError(f"motion.jaw_bottom_min_um ({self.jaw_bottom_min_um:g}) must not exceed "
                                 f"motion.jaw_bottom_max_um ({self.jaw_bottom_max_um:g})")

    @property
    def jaw_bottom_range_um(self) -> tuple[float, float]:
        return self.jaw_bottom_min_um, self.jaw_bottom_max_um


@dataclass
class Phase:
    """Grippers' targets (their frames, µm, the position to command) and the speed."""

    name: str
    targets: dict[str, np.ndarray]
    speed_um_s: float


@dataclass
class Plan:
    phases: list[Phase] = field(default_factory=list)

    def add(self, name: str, targets: dict, speed_um_s: float) -> None:
        self.phases.append(Phase(name, {k: np.asarray(v, dtype=np.float64) for k, v in targets.items()}, speed_um_s))


class MotionChecker:
    """Checks phases against the rig's limits, keep-out zones, the glass and
    the other grippers (``frames``: :class:`~fibrobot_core.automation.frames.RigFrames`)."""

    def __init__(self, rig, frames, params: MotionParams = MotionParams()):
        self.rig, self.frames, self.params = rig, frames, params
        names = [m for m in rig.manipulators if m in frames]
        self.common = names[0] if names else None
        self._to_common = {m: self._affine_to_common(m) for m in names}

    def _affine_to_common(self, name: str) -> np.ndarray:
        """A 3x4 affine map from ``name``'s frame to the common frame, fitted to transferred points
        (the frames differ by a rigid motion up to calibration error)."""
        base = np.array([[0, 0, 0], [3000, 0, 0], [0, 3000, 0], [0, 0, 1000], [3000, 3000, 1000]], dtype=float)
        base += np.array([0.0, 0.0, self.frames[name].glass_z_um])
        out = self.frames.transfer(base, name, self.common)
        A = np.column_stack([base, np.ones(len(base))])
        M, *_ = np.linalg.lstsq(A, out, rcond=None)
        return M.T

    def to_common(self, name: str, points_um) -> np.ndarray:
        pts = np.atleast_2d(np.asarray(points_um, dtype=np.float64))
        M = self._to_common[name]
        return pts @ M[:, :3].T + M[:, 3]

    def glass_safe_position(self, name: str, position_um, height_um: float | None = None) -> np.ndarray:
        """``position_um`` raised (if need be) so that the tip is at the safe height (or ``height_um``)."""
        f = self.frames[name]
        p = np.array(position_um, dtype=np.float64)
        height = self.params.safe_height_um if height_um is None else height_um
        safe_z = f.glass_z_um + height - f.marker_to_tip_um[2]
        p[2] = max(p[2], safe_z)
        return p

    def _body(self, name: str, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Capsule axes (tip, back end) in the common frame's glass plane, for (T, 3) positions."""
        f = self.frames[name]
        tips = self.to_common(name, positions + f.marker_to_tip_um)
        backs = self.to_common(name, positions + f.marker_to_tip_um - np.array([0.0, self.params.body_length_um, 0.0]))
        return tips[:, :2], backs[:, :2]

    @staticmethod
    def _axis_path(start: np.ndarray, end: np.ndarray, speed: float, times: np.ndarray) -> np.ndarray:
        delta = end - start
        travelled = np.minimum(np.abs(delta)[None, :], speed * times[:, None])
        return start[None, :] + np.sign(delta)[None, :] * travelled

    def check(self, phase: Phase, current: dict[str, np.ndarray]) -> None:
        """Raise :class:`PlanRefused` naming the rule a phase would break."""
        p = self.params
        for name, target in phase.targets.items():
            try:
                self.rig.manipulators[name].check(tuple(target))
            except LimitError as exc:
                raise PlanRefused(f"{phase.name}: {exc}") from None
        duration = max((np.max(np.abs(t - current[n])) / phase.speed_um_s for n, t in phase.targets.items()),
                       default=0.0)
        steps = max(2, int(np.ceil(duration * phase.speed_um_s / p.sample_um)) + 1)
        times = np.linspace(0.0, duration, steps)
        paths = {}
        for name in current:
            if name in phase.targets:
                paths[name] = self._axis_path(current[name], phase.targets[name], phase.speed_um_s, times)
            else:
                paths[name] = np.repeat(current[name][None], steps, axis=0)
        for name in phase.targets:
            f, path = self.frames[name], paths[name]
            tip_above_glass = path[:, 2] + f.marker_to_tip_um[2] - f.glass_z_um
            floor = min(p.min_tip_above_glass_um, tip_above_glass[0])  # a tip found low may still rise
            if tip_above_glass.min() < floor - 1e-6:
                raise PlanRefused(f"{phase.name}: gripper {name}'s tip would go {-tip_above_glass.min():.1f} µm "
                                  "below the glass")
            for box in self.rig.manipulators[name].keep_out:
                inside = [box.contains(tuple(q)) for q in path]
                if any(inside):
                    q = path[inside.index(True)]
                    raise PlanRefused(f"{phase.name}: gripper {name} would pass through a keep-out zone "
                                      f"{box.low} .. {box.high} µm at {tuple(round(v, 1) for v in q)} µm")
        bodies = {n: self._body(n, paths[n]) for n in paths if n in self._to_common}
        names = sorted(bodies)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                if a not in phase.targets and b not in phase.targets:
                    continue
                d = _segment_distances(*bodies[a], *bodies[b])
                k = int(np.argmin(d))
                if d[k] < 2 * p.body_radius_um:
                    raise PlanRefused(f"{phase.name}: grippers {a} and {b} would come within {d[k]:.0f} µm of "
                                      f"each other (at least {2 * p.body_radius_um:.0f} µm needed)")

    def current_positions(self, names=None) -> dict[str, np.ndarray]:
        names = names or [m for m in self.rig.manipulators if m in self.frames]
        return {n: np.array(self.rig.manipulators[n].position_um()) for n in names}


def _segment_distances(a0, a1, b0, b1) -> np.ndarray:
    """Distances between segments a0-a1 and b0-b1 (each (T, 2)), per row."""
    def point_seg(p, s0, s1):
        d = s1 - s0
        t = np.clip(np.einsum("ij,ij->i", p - s0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0, 1)
        return np.linalg.norm(p - (s0 + t[:, None] * d), axis=1)

    def crosses(p0, p1, q0, q1):
        def orient(a, b, c):
            return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
        return (orient(p0, p1, q0) != orient(p0, p1, q1)) & (orient(q0, q1, p0) != orient(q0, q1, p1))

    d = np.minimum.reduce([point_seg(a0, b0, b1), point_seg(a1, b0, b1), point_seg(b0, a0, a1),
                           point_seg(b1, a0, a1)])
    return np.where(crosses(a0, a1, b0, b1), 0.0, d)


def run_phase(rig, checker: MotionChecker, phase: Phase, *, timeout_margin_s: float = 5.0, control=None) -> None:
    """Check, then move: every gripper of the phase at once, each at the phase's speed;
    waits for all, checking for cancel (``control``) while waiting."""
    current = checker.current_positions()
    checker.check(phase, current)
    statuses = []
    try:
        for name, target in phase.targets.items():
            m = rig.manipulators[name]
            for axis in (m.x, m.y, m.z):
                if axis.speed != phase.speed_um_s:
                    axis.set_speed(phase.speed_um_s)
            statuses += m.move_to_um(tuple(target))
        check = None if control is None else control.checkpoint
        for st in statuses:
            st.wait(st.timeout_s + timeout_margin_s, check=check)
    except BaseException:
        for st in statuses:
            if not st.done:
                st.axis.stop()
        raise


def retract_to_safe_state(rig, checker: MotionChecker | None, log=None) -> list[str]:
    """Stop every axis, then raise each manipulator's tip straight up to the
    safe height.  Returns what could not be done (empty: safe); ``log(sentence)``
    hears every motion of it (the operator's log)."""
    log = log or (lambda sentence: None)
    problems = list(rig.stop_all())
    log("safe state: every axis stopped" + (f" ({'; '.join(problems)})" if problems else ""))
    if checker is None:
        return problems
    for name in list(checker._to_common):
        m = rig.manipulators[name]
        try:
            pos = np.array(m.position_um())
            safe = checker.glass_safe_position(name, pos)
            if safe[2] > pos[2] + 1e-6:
                to = float(min(safe[2], m.z.limits.high))
                m.z.set_speed(checker.params.approach_speed_um_s)
                log(f"safe state: {name} raised from z = {pos[2]:.1f} µm to {to:.1f} µm")
                with rig.safe_motion():  # (allowed after a stop: it is what a stop ends in)
                    status = m.z.move_to_um(to)
                status.wait()
        except FibrobotError as exc:
            problems.append(f"{name}: could not retract ({exc})")
            log(f"safe state: {name} could not be raised ({exc})")
    return problems
