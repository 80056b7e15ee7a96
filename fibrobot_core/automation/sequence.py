"""The automated grasp sequences as explicit state machines (no Qt).

One machine runs one cycle on one target.  Its states, in order (each a
:class:`Step` with a time limit; each reports progress, and the control's
checkpoint is passed at every step and while any axis moves, so a cycle
can be paused and aborted anywhere)::

    acquire -> detect -> choose -> reconstruct -> grasp_points -> supervise
      -> align -> reimage -> transfer -> plan -> open -> approach -> descend
      -> close -> lift (fibers) | pull (bonds) -> verify -> release

- wet fiber lift (Fibrobot I: N and S, one top camera, 2D on the glass),
- dry fiber lift (Fibrobot II: N and S, 3D from the two views),
- bond grasp-and-pull (N and S on the primary fiber, W on the secondary;
  W pulls away and the re-imaged secondary shows whether the bond broke).

A step returns the name of the next state (``"choose"`` again after the
operator rejects a target, ``"done"`` to end early) or None for the next in
order.  Any error ends in the safe state (stop every axis, raise every tip
to the safe height) with the error named as the cycle's cause; an abort too.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from psygnal import Signal

from fibrobot_core.automation.control import Aborted, SequenceControl, StepTimeout
from fibrobot_core.automation.motion import (
    MotionChecker,
    MotionParams,
    Plan,
    PlanRefused,
    retract_to_safe_state,
    run_phase,
)
from fibrobot_core.automation.targets import (
    Candidate,
    carry_points,
    crop_around,
    detect,
    find_again,
    project_to_view,
    share_still_lying,
)
from fibrobot_core.errors import BadInputError, Disconnected, FibrobotError

FIBER_STEPS = ("acquire", "detect", "choose", "reconstruct", "grasp_points", "supervise", "align", "reimage",
               "transfer", "plan", "open", "approach", "descend", "close", "lift", "verify", "release")
BOND_STEPS = FIBER_STEPS[:14] + ("pull", "verify", "release")

#: each step's limit (s of clock time plus computation): motion steps from
#: the longest travel at the approach speed with a margin; imaging steps
#: leave room for a few lost replies (1 s each) while the positions are read
STEP_TIMEOUT_S = {"acquire": 15.0, "detect": 10.0, "choose": 20.0, "reconstruct": 5.0, "grasp_points": 2.0,
                  "supervise": 3600.0, "align": 20.0, "reimage": 15.0, "transfer": 2.0, "plan": 5.0,
                  "open": 5.0, "approach": 30.0, "descend": 20.0, "close": 10.0, "lift": 20.0, "pull": 20.0,
                  "verify": 15.0, "release": 40.0}

GRIPPERS = {"fiber": ("N", "S"), "bond": ("N", "S", "W")}


@dataclass
class Proposal:
    """What the operator confirms in supervised mode: the target and its grasp
    points (the analysis frame, before the stage turn) by gripper."""

    mode: str
    candidate: Candidate
    points_um: dict[str, np.ndarray]
    points_px: dict[str, list[list[float]]]  # gripper -> (u, v) in each view
    warnings: list[str] = field(default_factory=list)


@dataclass
class Decision:
    action: str  # "accept", "reject" or "override"
    points_um: dict[str, np.ndarray] | None = None  # override: the new points (from the override API)
    overrides: list = field(default_factory=list)  # the override records (displacement, warnings, forced)


@dataclass
class CycleResult:
    mode: str
    outcome: str  # "success", "failure", "nothing" (no graspable target), "aborted", "fault"
    cause: str | None
    cycle_s: float = 0.0  # clock time (simulated motion on a virtual clock) plus computation
    compute_s: float = 0.0
    target: dict | None = None  # geometry of the target
    grasp_points_um: dict | None = None  # final, in each gripper's frame (tips)
    overrides: list = field(default_factory=list)
    break_force_mN: float | None = None
    steps: list[tuple[str, float]] = field(default_factory=list)  # (step, seconds)
    graspable: int = 0  # graspable objects seen at detection
    objects: int = 0
    safe_state: list[str] | None = None  # problems reaching the safe state (None: not needed)
    judge: list | None = None  # the simulated rig's verdicts, per gripper

    def to_dict(self) -> dict:
        return {"mode": self.mode, "outcome": self.outcome, "cause": self.cause, "cycle_s": round(self.cycle_s, 3),
                "compute_s": round(self.compute_s, 4), "target": self.target,
                "grasp_points_um": self.grasp_points_um, "overrides": self.overrides,
                "break_force_mN": self.break_force_mN, "steps": [[n, round(s, 4)] for n, s in self.steps],
                "graspable": self.graspable, "objects": self.objects, "safe_state": self.safe_state,
                "judge": self.judge}


class SequenceEvents:
    """Plain-Python signals (the GUI re-emits them as Qt signals)."""

    step = Signal(str, int, int)  # step name, index, total
    progress = Signal(str, float)  # message, fraction of the cycle
    proposal = Signal(object)  # a Proposal waiting for the operator (supervised mode)
    detected = Signal(object)  # the cycle's Detection (its candidates in 3D), for a display
    target = Signal(object)  # the Candidate chosen, and again as re-imaged after the stage's turn
    finished = Signal(object)  # the CycleResult
    log = Signal(dict)  # every event, as the run folder's event log writes it


Supervisor = Callable[[Proposal], Decision]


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


class GraspCycle:
    """One cycle on ``bench`` (rig and cameras) with the manipulators' ``frames``."""

    def __init__(self, bench, frames, mode: str, *, params: MotionParams = MotionParams(), vision_params=None,
                 control: SequenceControl | None = None, events: SequenceEvents | None = None,
                 supervisor: Supervisor | None = None, recorder=None,
                 exclude: Callable[[Candidate], bool] | None = None):
        if mode not in ("wet", "dry-fiber", "bond"):
            raise BadInputError(f"mode must be wet, dry-fiber or bond, got {mode!r}")
        self.bench, self.rig, self.frames, self.mode = bench, bench.rig, frames, mode
        self.params, self.vision_params = params, vision_params
        self.control = control or SequenceControl()
        self.events = events or SequenceEvents()
        self.supervisor = supervisor
        self.recorder = recorder
        self.exclude = exclude or (lambda c: False)
        self.kind = "bond" if mode == "bond" else "fiber"
        self.grippers = GRIPPERS[self.kind]
        for g in self.grippers:
            if g not in frames:
                raise BadInputError(f"{mode} needs a calibration of manipulator {g}")
            if g not in self.rig.manipulators or g not in self.rig.grippers:
                raise BadInputError(f"{mode} needs manipulator and gripper {g} on this rig")
        self.checker = MotionChecker(self.rig, frames, params)
        self.steps = BOND_STEPS if self.kind == "bond" else FIBER_STEPS
        self.image_shape = None
        self._compute_s = 0.0

    # -- running --------------------------------------------------------------
    def run(self) -> CycleResult:
        clock = self.bench.clock
        t0, w0 = clock.now(), time.perf_counter()
        self._compute_s = 0.0
        self.result = CycleResult(self.mode, "failure", None)
        self.state: dict = {"rejected": set()}
        sim = getattr(self.bench, "simulation", None)
        self._judge_from = 0 if sim is None else len(sim.handling.log.grasps)
        name = self.steps[0]
        try:
            while name != "done":
                self.control.checkpoint()
                index = self.steps.index(name)
                self.events.step.emit(name, index, len(self.steps))
                self.events.progress.emit(name, index / len(self.steps))
                self._log("step", step=name)
                self.control.start_step(name, STEP_TIMEOUT_S[name], clock)
                s0, sw = clock.now(), time.perf_counter()
                nxt = getattr(self, f"_{name}")()
                self.result.steps.append((name, clock.now() - s0 + (time.perf_counter() - sw
                                                                     if self.bench.virtual_time else 0.0)))
                self.control.checkpoint()
                if nxt is None:
                    nxt = self.steps[index + 1] if index + 1 < len(self.steps) else "done"
                name = nxt
        except Aborted as exc:
            self._fail("aborted", str(exc))
        except Disconnected as exc:
            self._fail("fault", f"{name}: connection lost ({exc}): reconnect the controller")
        except (StepTimeout, FibrobotError) as exc:
            self._fail("fault" if not isinstance(exc, (PlanRefused, BadInputError)) else "failure",
                       f"{name}: {exc}")
        finally:
            self.control._deadline = None
        self.result.compute_s = self._compute_s
        wall = time.perf_counter() - w0
        self.result.cycle_s = clock.now() - t0 + (self._compute_s if self.bench.virtual_time else 0.0)
        if not self.bench.virtual_time:
            self.result.cycle_s = wall
        self._judge_into_result()
        self._log("finished", **{k: v for k, v in self.result.to_dict().items() if k in ("outcome", "cause")})
        self.events.finished.emit(self.result)
        return self.result

    def _fail(self, outcome: str, cause: str) -> None:
        self.result.outcome, self.result.cause = outcome, cause
        self._log("fault" if outcome == "fault" else outcome, cause=cause)
        self.result.safe_state = retract_to_safe_state(self.rig, self.checker)
        for g in self.grippers:  # jaws open: whatever they held is let go where it is
            try:
                self.rig.grippers[g].open_to_um(self.params.opening_um).wait()
            except FibrobotError as exc:
                self.result.safe_state.append(f"gripper {g}: {exc}")

    @contextlib.contextmanager
    def _computing(self):
        """Counts the wall time inside as computation (the cycle's compute_s)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self._compute_s += time.perf_counter() - t

    def _log(self, event: str, **data) -> None:
        doc = {"event": event, "mode": self.mode, "t_s": round(self.bench.clock.now(), 4), **data}
        self.events.log.emit(doc)
        if self.recorder is not None:
            self.recorder.event(doc)

    def _grab(self, why: str) -> list[np.ndarray]:
        frames = []
        for cam in self.bench.cameras:
            self.control.checkpoint()
            frames.append(cam.grab().image)
        self.image_shape = frames[0].shape
        if self.recorder is not None:
            self.recorder.frames(why, frames, self._metadata())
        return frames

    def _metadata(self) -> dict:
        rig = self.rig
        meta = {"time_s": self.bench.clock.now(), "wall_time": time.time()}
        try:
            meta["positions"] = {k: round(v, 3) for k, v in rig.positions().items()}
        except FibrobotError as exc:
            meta["positions_error"] = str(exc)
        if rig.optics is not None:
            try:
                meta["zoom"] = rig.optics.zoom()
            except FibrobotError:
                pass
        meta["exposure_us"] = [c.exposure_us for c in self.bench.cameras]
        return meta

    # -- the steps ------------------------------------------------------------
    def _acquire(self):
        self.state["images"] = self._grab("detect")

    def _detect(self):
        with self._computing():
            self.state["detection"] = detect(self.state["images"], self.frames, self.mode, params=self.vision_params)
        d = self.state["detection"]
        if not self.state.get("looked_again"):
            self.result.objects = d.objects
        self.result.graspable = max(self.result.graspable, min(len(d.candidates), self.result.objects))
        self._log("detected", objects=d.objects, graspable=len(d.candidates))
        self.events.detected.emit(d)

    def _choose(self):
        """The graspable target that is quickest to reach (stage turn and travel
        from the grippers' ready positions), and whose plan passes the checks."""
        d = self.state["detection"]
        with self._computing():
            ready = None if self.image_shape is None else ready_positions(
                self.rig, self.frames, self.checker, self.image_shape, self.params)
            order = sorted(range(len(d.candidates)), key=lambda i: self._estimated_s(d.candidates[i], ready))
        for i in order:
            c = d.candidates[i]
            if i in self.state["rejected"] or self.exclude(c):
                continue
            with self._computing():
                why = self._plan_problem_before_turn(c)
            if why:
                self.state["rejected"].add(i)
                self._log("skipped", target=c.entry["id"], reason=why)
                continue
            self.state["index"], self.state["target"] = i, c
            self._log("chosen", target=c.entry["id"])
            self.events.target.emit(c)
            return None
        if d.flagged and not self.state.get("looked_again"):
            # objects that run along the views' epipolar lines are not known in 3D: turn
            # the stage so that the nearest-to-level one is seen across them, and look again
            entry, turn, _c = min(d.flagged, key=lambda t: abs(t[1]))
            self.state["looked_again"] = True
            self._turn_stage(turn, why=f"to see object {entry['id']} across the epipolar lines")
            return "acquire"
        self.result.outcome = "nothing"
        self.result.cause = "no graspable target" + ("" if d.candidates else " in view")
        return "done"

    def _turn_stage(self, angle: float, *, why: str) -> None:
        rotary = self.rig.rotary
        if rotary is None or abs(angle) < 0.05:
            return
        start = rotary.angle_deg()
        target = (start + angle + 180.0) % 360.0 - 180.0
        lo, hi = rotary.limits.low, rotary.limits.high
        if not lo <= target <= hi:
            raise PlanRefused(f"the turn to {target:.1f} degrees is outside the rotary stage's limits")
        rotary.move_to_deg(target).wait(check=self.control.checkpoint)
        self._log("turned", angle_deg=round(angle, 3), stage_deg=round(target, 3), why=why)

    def _points_after_turn(self, c: Candidate) -> tuple[float, np.ndarray]:
        angle = self._turn_for(c, c.points_um)
        axis = self.frames["N"].rotary_axis
        if axis is None:
            return angle, np.vstack(c.points_um)
        from fibrobot_core.calibration.rotary_axis import rotate_about_axis

        return angle, rotate_about_axis(np.vstack(c.points_um), axis.centre_um, axis.direction, angle)

    def _estimated_s(self, c: Candidate, ready: dict | None) -> float:
        try:
            angle, after = self._points_after_turn(c)
        except FibrobotError:
            return float("inf")
        rotary = self.rig.rotary
        turn_s = abs(angle) / rotary.speed if rotary is not None else 0.0
        if ready is None:
            return turn_s
        travel = 0.0
        for g, p in self._assign(after).items():
            if g in ready:
                tip_ready = self.frames.transfer(self.frames[g].tip_um(ready[g]), g, "N")[0]
                travel = max(travel, float(np.max(np.abs(tip_ready[:2] - p[:2]))))
        return turn_s + 2 * travel / self.params.approach_speed_um_s

    def _plan_problem_before_turn(self, c: Candidate) -> str | None:
        """A cheap look ahead: the grasp points after the turn must be within
        reach, clear of each other's grippers (with the calibrated rotary axis)."""
        axis = self.frames["N"].rotary_axis
        if axis is None:
            return None
        angle, after = self._points_after_turn(c)
        if self.image_shape is not None:
            from fibrobot_core.calibration.rotary_axis import rotate_about_axis

            whole = c.centerline_um if c.secondary_um is None else np.vstack([c.centerline_um, c.secondary_um])
            moved = rotate_about_axis(whole, axis.centre_um, axis.direction, angle)
            h, w = self.image_shape
            for k in range(len(self.frames["N"].matrices)):
                uv = project_to_view(self.frames, "N", moved, k)
                if uv.min() < 10 or uv[:, 0].max() > w - 11 or uv[:, 1].max() > h - 11:
                    return f"the turn of {angle:.0f} degrees would take part of it out of view {k + 1}"
        points = self._assign(after)
        try:
            tips = self._tips_in_own_frames(points)
            current = self.checker.current_positions()
            for phase in self._make_plan(tips).phases[:3]:
                self.checker.check(phase, current)
                current = {**current, **phase.targets}
        except FibrobotError as exc:
            return str(exc)
        return None

    def _reconstruct(self):
        c = self.state["target"]
        if self.kind == "fiber" and self.mode != "wet":
            sigma = c.entry.get("uncertainty_um") or []
            if sigma and max(sigma) > 50.0:
                self._log("warning", message=f"target's reconstruction is uncertain up to {max(sigma):.0f} µm")
        self.result.target = _geometry(c)

    def _grasp_points(self):
        c = self.state["target"]
        self.state["points"] = list(c.points_um)

    def _supervise(self):
        if self.supervisor is None:
            return None
        c = self.state["target"]
        named = self._assign(np.vstack(self.state["points"]))
        proposal = Proposal(self.mode, c, named, {g: [project_to_view(self.frames, "N", p, k)[0].tolist()
                                                      for k in range(len(self.bench.cameras))]
                                                  for g, p in named.items()})
        self.events.proposal.emit(proposal)
        decision = self.supervisor(proposal)
        self._log("decision", action=decision.action, target=c.entry["id"], overrides=decision.overrides)
        if decision.action == "reject":
            self.state["rejected"].add(self.state["index"])
            return "choose"
        if decision.action == "override":
            pts = decision.points_um
            self.state["points"] = [pts[g] for g in self._gripper_order(named)]
            self.state["overridden"] = True
            self.result.overrides = list(decision.overrides)
        elif decision.action != "accept":
            raise BadInputError(f"decision must be accept, reject or override, not {decision.action!r}")
        return None

    def _gripper_order(self, named: dict) -> list[str]:
        """The grippers in the order of ``state["points"]``."""
        pts = self.state["points"]
        order = []
        for p in pts:
            order.append(min(named, key=lambda g: np.linalg.norm(named[g] - p) if g not in order else np.inf))
        return order

    def _turn_for(self, c: Candidate, points) -> float:
        """The stage turn.  SPEC 6.5 turns the line between N's and S's points
        along Y (a bond: the primary line, by the supplementary angle if W's
        point would land east).  The jaws, though, close across the sections
        they hold, which the rules let deviate from that line by up to their
        straightness tolerance; so the turn is then refined, within 20 degrees
        of SPEC 6.5's, to the one that brings the worst section nearest its
        jaws' perpendicular (N and S: along Y; W: along X)."""
        from fibrobot_core.grasp.alignment import align_bond, alignment_angle_deg

        if self.kind == "bond":
            axis = self.frames["N"].rotary_axis
            if axis is None:
                raise BadInputError("a bond needs the calibrated rotary axis (its turn keeps W's point west)")
            base = align_bond(np.vstack(points[:2]), points[2], c.bond_point_um, axis).angle_deg
            sections = [(c.centerline_um, points[0], 90.0), (c.centerline_um, points[1], 90.0),
                        (c.secondary_um, points[2], 0.0)]
        else:
            base = alignment_angle_deg(points[0], points[1])
            sections = [(c.centerline_um, points[0], 90.0), (c.centerline_um, points[1], 90.0)]
        dirs = [(section_direction_deg(curve, p, self.params.section_half_um), want) for curve, p, want in sections]
        if any(d is None for d, _w in dirs):
            return base
        trial = base + np.arange(-20.0, 20.01, 0.5)
        worst = np.max([np.abs((d + trial - want + 90.0) % 180.0 - 90.0) for d, want in dirs], axis=0)
        best = trial[int(np.argmin(worst + 1e-3 * np.abs(trial - base)))]
        return float((best + 180.0) % 360.0 - 180.0)

    def _align(self):
        c = self.state["target"]
        angle = self._turn_for(c, self.state["points"])
        self.state["turn_deg"] = angle
        self._turn_stage(angle, why="alignment (SPEC 6.5)")

    def _reimage(self):
        c = self.state["target"]
        images = self._grab("after turn")
        with self._computing():
            predicted = None
            axis = self.frames["N"].rotary_axis
            if axis is not None:  # only where the target now lies, predicted by the calibrated axis
                from fibrobot_core.calibration.rotary_axis import rotate_about_axis

                turn = self.state["turn_deg"]
                moved = rotate_about_axis(c.centerline_um, axis.centre_um, axis.direction, turn)
                predicted = moved.mean(axis=0)
                whole = moved if c.secondary_um is None else np.vstack(
                    [moved, rotate_about_axis(c.secondary_um, axis.centre_um, axis.direction, turn)])
                crops, corners = crop_around(images, self.frames, "N", whole)
                again = detect(crops, self.frames, self.mode, params=self.vision_params, corners=corners)
            else:
                again = detect(images, self.frames, self.mode, params=self.vision_params)
            found = find_again(c, again, self.state["turn_deg"], predicted_centroid_um=predicted)
            if found is None and axis is not None and self._still_there(c, again, axis):
                found = self._predicted(c, axis)  # seen where predicted, its 3D result flagged: trust the axis
                self._log("predicted", target=c.entry["id"],
                          why="re-imaged object not graspable as seen now; "
                              "grasp points predicted by the calibrated axis")
        if found is None:
            raise PlanRefused("lost the target after the stage turn: re-imaged, no graspable object matches it")
        if self.state.get("overridden"):
            self.state["points"] = carry_points(self.state["points"], c, found)
        else:
            self.state["points"] = list(found.points_um)
        self.state["target"], self.state["images"] = found, images
        self.events.target.emit(found)

    def _still_there(self, c: Candidate, again, axis) -> bool:
        """The target seen after the turn where the axis predicts it (a fiber's
        centroid, a bond's bond point), as an object whose 3D result or grasp
        decision came out differently this time."""
        from fibrobot_core.calibration.rotary_axis import rotate_about_axis

        where = c.centroid_um if c.bond_point_um is None else c.bond_point_um
        predicted = rotate_about_axis(where[None], axis.centre_um, axis.direction, self.state["turn_deg"])[0]
        return any(np.linalg.norm(centre[:2] - predicted[:2]) < 100.0 for centre in again.seen_at)

    def _predicted(self, c: Candidate, axis) -> Candidate:
        from dataclasses import replace

        from fibrobot_core.calibration.rotary_axis import rotate_about_axis

        turn = self.state["turn_deg"]

        def rot(x):
            return None if x is None else rotate_about_axis(np.atleast_2d(x), axis.centre_um, axis.direction, turn)

        return replace(c, points_um=list(rot(np.vstack(c.points_um))), centerline_um=rot(c.centerline_um),
                       secondary_um=rot(c.secondary_um),
                       bond_point_um=None if c.bond_point_um is None else rot(c.bond_point_um)[0])

    def _assign(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """Grippers for points (the analysis frame, after the turn): N the northern
        of the pair (smaller y), S the other; a bond's third point is W's."""
        from fibrobot_core.grasp.alignment import assign_fiber_grippers

        out = dict(assign_fiber_grippers(points[:2]))
        if self.kind == "bond":
            out["W"] = points[2]
        return out

    def _tips_in_own_frames(self, points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each point in its gripper's own frame, at the jaw-bottom height: a
        little below the fiber's centerline and within a band above the glass."""
        p = self.params
        tips = {}
        for g, point in points.items():
            own = self.frames.transfer(point, "N", g)[0]
            glass = self.frames[g].glass_z_um
            lo, hi = p.jaw_bottom_range_um
            above = float(np.clip(own[2] - glass - p.jaw_bottom_below_fiber_um, lo, hi))
            tips[g] = np.array([own[0], own[1], glass + above])
        return tips

    def _transfer(self):
        with self._computing():
            named = self._assign(np.vstack(self.state["points"]))
            self.state["named"] = named
            self.state["tips"] = self._tips_in_own_frames(named)
        self.result.grasp_points_um = {g: np.round(t, 2).tolist() for g, t in self.state["tips"].items()}
        self._log("grasp points", tips_um=self.result.grasp_points_um)

    def _make_plan(self, tips: dict[str, np.ndarray]) -> Plan:
        p, f = self.params, self.frames
        plan = Plan()
        cmd = {g: f.command_for_tip(g, t) for g, t in tips.items()}
        safe = {g: self.checker.glass_safe_position(g, c) for g, c in cmd.items()}
        plan.add("approach", safe, p.approach_speed_um_s)
        plan.add("descend", {g: c + np.array([0, 0, p.final_approach_um]) for g, c in cmd.items()},
                 p.approach_speed_um_s)
        plan.add("final descent", cmd, p.final_speed_um_s)
        if self.kind == "bond":
            plan.add("pull", {"W": cmd["W"] - np.array([0.0, p.pull_um, 0.0])}, p.pull_speed_um_s)
        else:
            plan.add("lift", {g: c + np.array([0, 0, p.lift_um]) for g, c in cmd.items()}, p.approach_speed_um_s)
        return plan

    def _plan(self):
        with self._computing():
            plan = self._make_plan(self.state["tips"])
            current = self.checker.current_positions()
            for phase in plan.phases:  # the whole plan, from where the grippers are now
                self.checker.check(phase, current)
                current = {**current, **phase.targets}
        self.state["plan"] = {ph.name: ph for ph in plan.phases}

    def _open(self):
        self.state["opening"] = [self.rig.grippers[g].open_to_um(self.params.opening_um) for g in self.grippers]

    def _run(self, phase_name: str) -> None:
        with self._computing():
            phase = self.state["plan"][phase_name]
        run_phase(self.rig, self.checker, phase, control=self.control)

    def _approach(self):
        self._run("approach")
        for st in self.state.pop("opening", []):
            st.wait(check=self.control.checkpoint)

    def _descend(self):
        self._run("descend")
        self._run("final descent")

    def _close(self):
        statuses = [self.rig.grippers[g].close() for g in self.grippers]
        for st in statuses:
            st.wait(check=self.control.checkpoint)

    def _lift(self):
        self.state["before"] = self.state["images"]
        self._run("lift")

    def _pull(self):
        self.state["before"] = self.state["images"]
        self._run("pull")

    def _verify(self):
        images = self._grab("verify")
        c = self.state["target"]
        before = self.state["before"][0]
        with self._computing():
            if self.kind == "fiber":
                share = share_still_lying(before, images[0], self._path_in_view(c))
                ok = share < 0.3
                why = None if ok else f"the fiber did not come up ({100 * share:.0f}% of it still lies there)"
            else:
                far = self._far_end_of_secondary(c)
                share = share_still_lying(before, images[0], far)
                ok = share < 0.3
                why = None if ok else ("the bond did not break: the secondary fiber's far end has not moved "
                                       f"({100 * share:.0f}% still there)")
        self.result.outcome = "success" if ok else "failure"
        self.result.cause = why
        if ok and self.kind == "bond":
            self.result.break_force_mN = self._simulated_break_force()
        self._log("verified", outcome=self.result.outcome, cause=why)

    def _path_in_view(self, c: Candidate) -> np.ndarray:
        return project_to_view(self.frames, "N", c.centerline_um, 0)

    def _far_end_of_secondary(self, c: Candidate) -> np.ndarray:
        """The last 150 µm of the secondary fiber at the end away from W's point."""
        from fibrobot_core.stereo.curves import arc_length

        sec = c.secondary_um
        w_point = self.state["points"][2]
        if np.linalg.norm(sec[-1] - w_point) < np.linalg.norm(sec[0] - w_point):
            sec = sec[::-1]  # the far end last
        s = arc_length(sec[:, :2])
        return project_to_view(self.frames, "N", sec[s >= s[-1] - 150.0], 0)

    def _simulated_break_force(self) -> float | None:
        sim = getattr(self.bench, "simulation", None)
        if sim is None or not sim.handling.log.breaks:
            return None
        return round(sim.handling.log.breaks[-1].force_mN, 3)

    def _release(self):
        p = self.params
        if self.kind == "bond":  # let the pulled-apart fibers go where they lie
            for st in [self.rig.grippers[g].open_to_um(p.opening_um) for g in self.grippers]:
                st.wait(check=self.control.checkpoint)
        current = self.checker.current_positions()
        from fibrobot_core.automation.motion import Phase

        # straight up clear of the sample, then on to the waiting positions (rising to the safe height on the way)
        up = Phase("retract", {g: self.checker.glass_safe_position(g, current[g], p.clear_height_um)
                               for g in self.grippers}, p.approach_speed_um_s)
        if any(np.any(up.targets[g] != current[g]) for g in self.grippers):
            run_phase(self.rig, self.checker, up, control=self.control)
        ready = ready_positions(self.rig, self.frames, self.checker, self.image_shape, p)
        run_phase(self.rig, self.checker, Phase("to ready", {g: ready[g] for g in self.grippers},
                                                p.approach_speed_um_s), control=self.control)
        if self.kind == "fiber":  # a lifted fiber goes where the jaws let it go, outside the view
            for st in [self.rig.grippers[g].open_to_um(p.opening_um) for g in self.grippers]:
                st.wait(check=self.control.checkpoint)

    def _judge_into_result(self) -> None:
        sim = getattr(self.bench, "simulation", None)
        if sim is None:
            return
        grasps = sim.handling.log.grasps[self._judge_from:]
        self.result.judge = [{"gripper": g, "holds": v.holds, "failed": v.failed,
                              "measured": {k: round(x, 2) for k, x in v.measured.items()}} for g, v in grasps]
        if self.result.outcome == "failure" and self.result.cause and "did not" in self.result.cause:
            failed = [f"{j['gripper']}: {j['failed']}" for j in self.result.judge if not j["holds"]]
            if failed:
                self.result.cause += f" (grasp judge: {', '.join(failed)})"


def section_direction_deg(centerline_um: np.ndarray, point_um, half_um: float) -> float | None:
    """The direction (deg, in the glass plane) of the centerline over +-``half_um``
    of arc around the point nearest ``point_um``."""
    from fibrobot_core.stereo.curves import arc_length

    xy = centerline_um[:, :2]
    s = arc_length(xy)
    k = int(np.argmin(np.linalg.norm(xy - np.asarray(point_um)[:2], axis=1)))
    a, b = np.interp([s[k] - half_um, s[k] + half_um], s, np.arange(len(s)))
    p, q = (np.array([np.interp(i, np.arange(len(s)), xy[:, j]) for j in range(2)]) for i in (a, b))
    d = q - p
    if np.hypot(*d) < 1e-6:
        return None
    return float(np.degrees(np.arctan2(d[1], d[0])))


def _geometry(c: Candidate) -> dict:
    e = c.entry
    out = {"id": e["id"], "kind": c.kind, "length_um": round(float(c.length_um), 2),
           "width_um": round(float(c.width_um), 2), "curl": e.get("curl"),
           "centerline_um": np.round(c.centerline_um, 2).tolist()}
    if c.kind == "bond":
        out["bond_point_um"] = np.round(c.bond_point_um, 2).tolist()
        out["secondary_um"] = np.round(c.secondary_um, 2).tolist()
    return out
