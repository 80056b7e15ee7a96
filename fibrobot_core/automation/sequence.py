"""The automated grasp sequences as explicit state machines (no Qt).

One machine runs one cycle on one target.  Its states, in order (each a
:class:`Step` of the step table, with a time limit; each reports progress,
and the control's checkpoint is passed at every step and while any axis
moves, so a cycle can be paused and aborted anywhere)::

    acquire -> detect -> choose -> reconstruct -> grasp_points -> supervise
      -> align -> reimage -> transfer -> plan -> open -> approach -> descend
      -> close -> lift (fibers) | pull (bonds) -> verify -> release

- wet fiber lift (Fibrobot I: N and S, one top camera, 2D on the glass),
- dry fiber lift (Fibrobot II: N and S, 3D from the two views),
- bond grasp-and-pull (N and S on the primary fiber, W on the secondary;
  W pulls away and the re-imaged secondary shows whether the bond broke).

A step returns the name of the next state (``"choose"`` again after the
operator rejects a target, ``"done"`` to end early) or None for the next in
order; the steps share a :class:`CycleState` (the geometry they use is in
:mod:`fibrobot_core.automation.cycle_geometry`).  Any error ends in the safe
state (stop every axis, raise every tip to the safe height) with the error
named as the cycle's cause; an abort too.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.automation.control import Aborted, SequenceControl, compile_s
from fibrobot_core.automation.cycle_geometry import (
    assign_grippers,
    far_end_of_secondary,
    grippers_for_turn,
    make_plan,
    plan_problem_before_turn,
    points_after_turn,
    ready_positions,
    rotated_candidate,
    section_direction_deg,
    stage_turn_deg,
    target_geometry,
    tips_in_own_frames,
)
from fibrobot_core.automation.cycle_types import CycleResult, Decision, Proposal, SequenceEvents, Supervisor
from fibrobot_core.automation.motion import (
    MotionChecker,
    MotionParams,
    Phase,
    PlanRefused,
    retract_to_safe_state,
    run_phase,
)
from fibrobot_core.automation.run_params import as_run_params, params_hash, with_motion
from fibrobot_core.automation.targets import (
    Candidate,
    Detection,
    carry_points,
    crop_around,
    detect,
    find_again,
    project_to_view,
    share_still_lying,
)
from fibrobot_core.calibration.rotary_axis import rotate_about_axis
from fibrobot_core.errors import BadInputError, Disconnected, FibrobotError
from fibrobot_core.hardware.grippers import wait_grips

__all__ = ["BOND_STEPS", "BOND_TABLE", "FIBER_STEPS", "FIBER_TABLE", "GRIPPERS", "STEP_TIMEOUT_S", "CycleResult",
           "CycleState", "Decision", "GraspCycle", "Proposal", "SequenceEvents", "Step", "Supervisor",
           "ready_positions", "section_direction_deg"]

GRIPPERS = {"fiber": ("N", "S"), "bond": ("N", "S", "W")}

#: smaller stage turns than this (deg) are not made
MIN_TURN_DEG = 0.05
#: a fiber's reconstruction this uncertain (µm, its largest sigma) is logged as a warning
UNCERTAIN_RECONSTRUCTION_UM = 50.0
#: the re-imaged object within this distance (µm, in the glass plane) of where the axis predicts
#: the target is the target, seen differently this time
PREDICTED_MATCH_UM = 100.0
#: verification: a fiber came up / a bond broke when under this share of the path looked at still lies there
STILL_LYING_MAX_SHARE = 0.3


@dataclass
class CycleState:
    """What the steps of one cycle hand on to each other."""

    rejected: set[int] = field(default_factory=set)  # candidates' indices not to choose again
    looked_again: bool = False  # the stage turned to see flagged objects across the epipolar lines
    images: list[np.ndarray] = field(default_factory=list)  # the last frames, one per camera
    before: list[np.ndarray] = field(default_factory=list)  # the frames before the lift or pull
    detection: Detection | None = None
    index: int = -1  # the target's index in the detection
    target: Candidate | None = None
    points: list[np.ndarray] = field(default_factory=list)  # grasp points (analysis frame), in N, S(, W) order
    overridden: bool = False  # the operator moved the points
    turn_deg: float = 0.0
    named: dict[str, np.ndarray] = field(default_factory=dict)  # the points by gripper, after the turn
    tips: dict[str, np.ndarray] = field(default_factory=dict)  # each gripper's tip in its own frame
    plan: dict[str, Phase] = field(default_factory=dict)  # the motion plan's phases by name
    opening: list = field(default_factory=list)  # the grippers' opening moves, waited for in the approach


@dataclass(frozen=True)
class Step:
    """One state of the machine: ``run(cycle)`` returns the next state's name or None."""

    name: str
    run: Callable[[GraspCycle], str | None]
    limit_s: float  # clock time plus computation, compiling kernels not counted


class GraspCycle:
    """One cycle on ``bench`` (rig and cameras) with the manipulators' ``frames``."""

    def __init__(self, bench, frames, mode: str, *, params: MotionParams | None = None, vision_params=None,
                 control: SequenceControl | None = None, events: SequenceEvents | None = None,
                 supervisor: Supervisor | None = None, recorder=None,
                 exclude: Callable[[Candidate], bool | str | None] | None = None,
                 prepare: Callable[[], None] | None = None, flat_fields=None, test=None):
        """``exclude(candidate)``: truthy (a reason, or True) for a candidate not to choose (a session's
        skip list), logged as "skipped".  ``prepare``: what must happen before the steps (the station's
        recovery after a fault, the grippers' ready approach), run inside the cycle's handler: a stop or
        fault there ends the cycle as one in a step would, in the safe state.  ``flat_fields``: each camera's
        FlatField (the imaging profile's), for the analysis when its illumination method is "flat-field".
        ``vision_params``: the parameter tree the cycle runs with (a :class:`RunParams`; a VisionParams or
        None take the default motion), kept whole as ``self.vision_params``; ``params``, if given, its motion
        (``self.params`` is always ``self.vision_params.motion``)."""
        if mode not in ("wet", "dry-fiber", "bond"):
            raise BadInputError(f"mode must be wet, dry-fiber or bond, got {mode!r}")
        self.bench, self.rig, self.frames, self.mode = bench, bench.rig, frames, mode
        self.vision_params = as_run_params(vision_params) if params is None else with_motion(vision_params, params)
        self.params, self.flat_fields = self.vision_params.motion, flat_fields
        self.bits = [cam.significant_bits for cam in bench.cameras]  # from each camera's pixel format
        self.control = control or SequenceControl()
        self.events = events or SequenceEvents()
        self.supervisor = supervisor
        self.recorder = recorder
        self.exclude = exclude or (lambda c: False)
        self.prepare = prepare
        self.test = test
        if test is not None and test.mode != mode:
            raise BadInputError(f"a {test.kind} test runs in the {test.mode} mode, not {mode}")
        self.kind = "bond" if mode == "bond" else "fiber"
        self.grippers = GRIPPERS[self.kind]
        for g in self.grippers:
            if g not in frames:
                raise BadInputError(f"{mode} needs a calibration of manipulator {g}")
            if g not in self.rig.manipulators or g not in self.rig.grippers:
                raise BadInputError(f"{mode} needs manipulator and gripper {g} on this rig")
        self.checker = MotionChecker(self.rig, frames, self.params)
        self.table = BOND_TABLE if self.kind == "bond" else FIBER_TABLE
        self.steps = tuple(s.name for s in self.table)
        self.image_shape = None
        self._compute_s = 0.0

    # -- running --------------------------------------------------------------
    def run(self) -> CycleResult:
        clock = self.bench.clock
        t0, w0 = clock.now(), time.perf_counter()
        self._compute_s = 0.0
        c0 = compile_s()
        self.result = CycleResult(self.mode, "failure", None, params_hash=params_hash(self.vision_params))
        self.state = CycleState()
        sim = getattr(self.bench, "simulation", None)
        self._judge_from = 0 if sim is None else len(sim.handling.log.grasps)
        name = self.steps[0]
        try:
            if self.prepare is not None:
                name = "prepare"
                self.control.checkpoint()
                self.prepare()
                name = self.steps[0]
            while name != "done":
                self.control.checkpoint()
                index = self.steps.index(name)
                step = self.table[index]
                self.events.step.emit(name, index, len(self.steps))
                self.events.progress.emit(name, index / len(self.steps))
                self._log("step", step=name)
                self.control.start_step(name, step.limit_s, clock)
                nxt = step.run(self)
                self.result.steps.append((name, self.control.step_elapsed_s()))
                self.control.checkpoint()
                if nxt is None:
                    nxt = self.steps[index + 1] if index + 1 < len(self.steps) else "done"
                name = nxt
        except Aborted as exc:
            self._fail("aborted", f"{name}: {exc}")
        except FibrobotError as exc:
            if self.control.aborted:  # (a move that ended because the stop came first)
                self._fail("aborted", f"{name}: {self.control.abort_reason} ({exc})")
            elif isinstance(exc, Disconnected):
                self._fail("fault", f"{name}: connection lost ({exc}): reconnect the controller")
            else:
                self._fail("fault" if not isinstance(exc, (PlanRefused, BadInputError)) else "failure",
                           f"{name}: {exc}")
        finally:
            self.control.end_step()
        self.result.compute_s = self._compute_s
        self.result.compile_s = compile_s() - c0
        wall = time.perf_counter() - w0
        if self.bench.virtual_time:
            self.result.cycle_s = clock.now() - t0 + self._compute_s + self.result.compile_s
        else:
            self.result.cycle_s = wall
        self._judge_into_result()
        self._log("finished", **{k: v for k, v in self.result.to_dict().items() if k in ("outcome", "cause")})
        self.events.finished.emit(self.result)
        return self.result

    def _fail(self, outcome: str, cause: str) -> None:
        self.result.outcome, self.result.cause = outcome, cause
        if self.test is not None and self.result.test is None:  # a test begun: its curve so far kept, not judged
            tested = self.test.interrupted(f"{outcome}: {cause}")
            if tested is not None:
                self.result.test, self.result.test_curve = tested.to_dict(), tested.curve
        self._log("fault" if outcome == "fault" else outcome, cause=cause)
        said = lambda sentence: self._log("safe_state", action=sentence)  # noqa: E731
        self.result.safe_state = retract_to_safe_state(self.rig, self.checker, log=said)
        for g in self.grippers:  # jaws open: whatever they held is let go where it is
            try:
                said(f"safe state: gripper {g} opened to {self.params.opening_um:g} µm")
                with self.rig.safe_motion():
                    status = self.rig.grippers[g].open_to_um(self.params.opening_um)
                status.wait()
            except FibrobotError as exc:
                self.result.safe_state.append(f"gripper {g}: {exc}")

    @contextlib.contextmanager
    def _computing(self):
        """Counts the wall time inside as computation (the cycle's compute_s), less compiling kernels."""
        t, c = time.perf_counter(), compile_s()
        try:
            yield
        finally:
            self._compute_s += (time.perf_counter() - t) - (compile_s() - c)

    def _log(self, event: str, **data) -> None:
        doc = {"event": event, "mode": self.mode, "t_s": round(self.bench.clock.now(), 4), **data}
        self.events.log.emit(doc)
        if self.recorder is not None:
            self.recorder.event(doc)

    def _grab(self, why: str) -> list[np.ndarray]:
        self.control.checkpoint()
        frames = [f.image for f in self.bench.views()]  # exposed after the last move settled, in sync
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
        self.state.images = self._grab("detect")

    def _detect(self):
        with self._computing():
            self.state.detection = detect(self.state.images, self.frames, self.mode, params=self.vision_params,
                                          flat_fields=self.flat_fields, significant_bits=self.bits)
        d = self.state.detection
        if not self.state.looked_again:
            self.result.objects = d.objects
        self.result.graspable = max(self.result.graspable, min(len(d.candidates), self.result.objects))
        self._log("detected", objects=d.objects, graspable=len(d.candidates), params_hash=self.result.params_hash)
        self.events.detected.emit(d)

    def _choose(self):
        """The graspable target that is quickest to reach (stage turn and travel
        from the grippers' ready positions), and whose plan passes the checks."""
        d = self.state.detection
        with self._computing():
            ready = None if self.image_shape is None else ready_positions(
                self.rig, self.frames, self.checker, self.image_shape, self.params)
            order = sorted(range(len(d.candidates)), key=lambda i: self._estimated_s(d.candidates[i], ready))
        for i in order:
            c = d.candidates[i]
            if i in self.state.rejected:
                continue
            if excluded := self.exclude(c):  # (e.g. failed earlier in the session: its reason, or True)
                self.state.rejected.add(i)
                self._log("skipped", target=c.entry["id"],
                          reason=excluded if isinstance(excluded, str) else "excluded")
                continue
            with self._computing():
                why = plan_problem_before_turn(self.frames, self.checker, self.params, self.kind, self.image_shape, c)
            if why:
                self.state.rejected.add(i)
                self._log("skipped", target=c.entry["id"], reason=why)
                continue
            self.state.index, self.state.target = i, c
            self._log("chosen", target=c.entry["id"])
            self.events.target.emit(c)
            return None
        if d.flagged and not self.state.looked_again:
            # objects that run along the views' epipolar lines are not known in 3D: turn
            # the stage so that the nearest-to-level one is seen across them, and look again
            entry, turn, _c = min(d.flagged, key=lambda t: abs(t[1]))
            self.state.looked_again = True
            self._turn_stage(turn, why=f"to see object {entry['id']} across the epipolar lines")
            return "acquire"
        self.result.outcome = "nothing"
        self.result.cause = "no graspable target" + ("" if d.candidates else " in view")
        return "done"

    def _turn_stage(self, angle: float, *, why: str) -> None:
        rotary = self.rig.rotary
        if rotary is None or abs(angle) < MIN_TURN_DEG:
            return
        start = rotary.angle_deg()
        target = (start + angle + 180.0) % 360.0 - 180.0
        lo, hi = rotary.limits.low, rotary.limits.high
        if not lo <= target <= hi:
            raise PlanRefused(f"the turn to {target:.1f} degrees is outside the rotary stage's limits")
        rotary.move_to_deg(target).wait(check=self.control.checkpoint)
        self._log("turned", angle_deg=round(angle, 3), stage_deg=round(target, 3), why=why)

    def _estimated_s(self, c: Candidate, ready: dict | None) -> float:
        try:
            angle, after = points_after_turn(self.frames, self.params, self.kind, c)
        except FibrobotError:
            return float("inf")
        rotary = self.rig.rotary
        turn_s = abs(angle) / rotary.speed if rotary is not None else 0.0
        if ready is None:
            return turn_s
        travel = 0.0
        for g, p in assign_grippers(self.kind, after).items():
            if g in ready:
                tip_ready = self.frames.transfer(self.frames[g].tip_um(ready[g]), g, "N")[0]
                travel = max(travel, float(np.max(np.abs(tip_ready[:2] - p[:2]))))
        return turn_s + 2 * travel / self.params.approach_speed_um_s

    def _reconstruct(self):
        c = self.state.target
        if self.kind == "fiber" and self.mode != "wet":
            sigma = c.entry.get("uncertainty_um") or []
            if sigma and max(sigma) > UNCERTAIN_RECONSTRUCTION_UM:
                self._log("warning", message=f"target's reconstruction is uncertain up to {max(sigma):.0f} µm")
        self.result.target = target_geometry(c)
        grasp = c.entry.get("grasp") or {}
        self.result.rules = grasp.get("rules") or c.entry.get("rules")  # (wet: the entry's own)

    def _grasp_points(self):
        c = self.state.target
        self.state.points = list(c.points_um)

    def _supervise(self):
        if self.supervisor is None:
            return None
        c = self.state.target
        named = grippers_for_turn(self.frames, self.params, self.kind, c, self.state.points)
        proposal = Proposal(self.mode, c, named, {g: [project_to_view(self.frames, "N", p, k)[0].tolist()
                                                      for k in range(len(self.bench.cameras))]
                                                  for g, p in named.items()}, params=self.vision_params)
        self.events.proposal.emit(proposal)
        decision = self.supervisor(proposal)
        self._log("decision", action=decision.action, target=c.entry["id"], overrides=decision.overrides)
        if decision.action == "reject":
            self.state.rejected.add(self.state.index)
            return "choose"
        if decision.action == "override":
            pts = decision.points_um
            self.state.points = [pts[g] for g in self._gripper_order(named)]
            self.state.overridden = True
            self.result.overrides = list(decision.overrides)
        elif decision.action != "accept":
            raise BadInputError(f"decision must be accept, reject or override, not {decision.action!r}")
        return None

    def _gripper_order(self, named: dict) -> list[str]:
        """The grippers in the order of ``state["points"]``."""
        pts = self.state.points
        order = []
        for p in pts:
            order.append(min(named, key=lambda g: np.linalg.norm(named[g] - p) if g not in order else np.inf))
        return order

    def _align(self):
        c = self.state.target
        angle = stage_turn_deg(self.frames, self.params, self.kind, c, self.state.points)
        self.state.turn_deg = angle
        self._turn_stage(angle, why="alignment (SPEC 6.5)")

    def _reimage(self):
        c = self.state.target
        images = self._grab("after turn")
        with self._computing():
            predicted = None
            axis = self.frames["N"].rotary_axis
            if axis is not None:  # only where the target now lies, predicted by the calibrated axis
                from fibrobot_core.calibration.rotary_axis import rotate_about_axis

                turn = self.state.turn_deg
                moved = rotate_about_axis(c.centerline_um, axis.centre_um, axis.direction, turn)
                predicted = moved.mean(axis=0)
                whole = moved if c.secondary_um is None else np.vstack(
                    [moved, rotate_about_axis(c.secondary_um, axis.centre_um, axis.direction, turn)])
                crops, corners = crop_around(images, self.frames, "N", whole)
                again = detect(crops, self.frames, self.mode, params=self.vision_params, corners=corners,
                               flat_fields=self.flat_fields, significant_bits=self.bits)
            else:
                again = detect(images, self.frames, self.mode, params=self.vision_params, flat_fields=self.flat_fields,
                               significant_bits=self.bits)
            found = find_again(c, again, self.state.turn_deg, predicted_centroid_um=predicted)
            if found is None and axis is not None and self._still_there(c, again, axis):
                # seen where predicted, its 3D result flagged: trust the axis
                found = rotated_candidate(c, axis, self.state.turn_deg)
                self._log("predicted", target=c.entry["id"],
                          why="re-imaged object not graspable as seen now; "
                              "grasp points predicted by the calibrated axis")
        if found is None:
            raise PlanRefused("lost the target after the stage turn: re-imaged, no graspable object matches it")
        if self.state.overridden:
            self.state.points = carry_points(self.state.points, c, found)
        else:
            self.state.points = list(found.points_um)
        self.state.target, self.state.images = found, images
        self.events.target.emit(found)

    def _still_there(self, c: Candidate, again, axis) -> bool:
        """The target seen after the turn where the axis predicts it (a fiber's
        centroid, a bond's bond point), as an object whose 3D result or grasp
        decision came out differently this time."""
        where = c.centroid_um if c.bond_point_um is None else c.bond_point_um
        predicted = rotate_about_axis(where[None], axis.centre_um, axis.direction, self.state.turn_deg)[0]
        return any(np.linalg.norm(centre[:2] - predicted[:2]) < PREDICTED_MATCH_UM for centre in again.seen_at)

    def _transfer(self):
        with self._computing():
            named = assign_grippers(self.kind, np.vstack(self.state.points))
            self.state.named = named
            self.state.tips = tips_in_own_frames(self.frames, self.params, named)
        self.result.grasp_points_um = {g: np.round(t, 2).tolist() for g, t in self.state.tips.items()}
        self._log("grasp points", tips_um=self.result.grasp_points_um)

    def _plan(self):
        with self._computing():
            plan = make_plan(self.frames, self.checker, self.params, self.kind, self.state.tips)
            current = self.checker.current_positions()
            for phase in plan.phases:  # the whole plan, from where the grippers are now
                self.checker.check(phase, current)
                current = {**current, **phase.targets}
        self.state.plan = {ph.name: ph for ph in plan.phases}

    def _open(self):
        self.state.opening = [self.rig.grippers[g].open_to_um(self.params.opening_um) for g in self.grippers]

    def _run(self, phase_name: str) -> None:
        with self._computing():
            phase = self.state.plan[phase_name]
        run_phase(self.rig, self.checker, phase, control=self.control)

    def _approach(self):
        self._run("approach")
        opening, self.state.opening = self.state.opening, []
        for st in opening:
            st.wait(check=self.control.checkpoint)

    def _descend(self):
        self._run("descend")
        self._run("final descent")

    def _close(self):
        """The jaws close together and hold where they meet the fiber (hardware/grippers.py): a fiber's
        jaws no further than its measured width less the squeeze margin; an empty close ends the cycle."""
        width = self.state.target.width_um if self.kind == "fiber" and self.state.target.width_um > 0 else None
        if self.test is not None:
            self.test.before_close(self)  # the sensor zeroed with nothing in the jaws
        grips = wait_grips([self.rig.grippers[g].close(expected_width_um=width) for g in self.grippers],
                           check=self.control.checkpoint)
        self.result.grips = [r.to_dict() for r in grips]
        self._log("closed", grips=self.result.grips)
        empty = [r for r in grips if r.empty]
        if empty:  # nothing to lift: the jaws are let go where they are and the grippers go back
            self.result.outcome, self.result.cause = "failure", "nothing in the jaws: " + "; ".join(
                r.describe() for r in empty)
            return "release"
        return None

    def _lift(self):
        self.state.before = self.state.images
        self._run("lift")
        if self.test is not None:
            # a fiber test needs the fiber up in both jaws: a jaw that met the fiber but did not hold it
            # would have the test pull on nothing (the verify then says why the cycle failed)
            with self._computing():
                up, _why = self._fiber_came_up(self._grab("before the test"))
            if up:
                self._force_test()
            else:
                self._log("test skipped", kind=self.test.kind, cause="the fiber did not come up")

    def _pull(self):
        self.state.before = self.state.images
        if self.test is not None:
            self._force_test()  # the bond's shear test is its pull
        else:
            self._run("pull")

    def _force_test(self):
        self._log("test", kind=self.test.kind, params=self.test.params.__dict__)
        self.control.extend_step(self.test.budget_s(self))  # the step's limit, and the test's own at its speeds
        result = self.test.run(self)
        self._log("tested", ended=result.ended, samples=len(result.curve["t_s"]), rate_hz=round(result.rate_hz, 1))

    def _verify(self):
        images = self._grab("verify")
        c = self.state.target
        before = self.state.before[0]
        with self._computing():
            if self.kind == "fiber":
                ok, why = self._fiber_came_up(images)
            else:
                far = far_end_of_secondary(self.frames, c, self.state.points[2])
                share = share_still_lying(before, images[0], far)
                ok = share < STILL_LYING_MAX_SHARE
                why = None if ok else ("the bond did not break: the secondary fiber's far end has not moved "
                                       f"({100 * share:.0f}% still there)")
        self.result.outcome = "success" if ok else "failure"
        self.result.cause = why
        if self.test is not None and self.test.result is not None:
            with self._computing():
                self.test.judge(self, bond_separated=ok if self.kind == "bond" else None)
            tested = self.test.result
            self.result.test, self.result.test_curve = tested.to_dict(), tested.curve
            if tested.failure_mode == "bond broke" and tested.analysis is not None:  # measured, not the simulator's
                self.result.break_force_mN = round(tested.analysis.peak_force_uN / 1000.0, 4)
        self._log("verified", outcome=self.result.outcome, cause=why)

    def _fiber_came_up(self, images) -> tuple[bool, str | None]:
        """Whether the lifted fiber left the glass: too little of it still lies where it lay (and why not)."""
        share = share_still_lying(self.state.before[0], images[0], self._path_in_view(self.state.target))
        ok = share < STILL_LYING_MAX_SHARE
        return ok, None if ok else f"the fiber did not come up ({100 * share:.0f}% of it still lies there)"

    def _path_in_view(self, c: Candidate) -> np.ndarray:
        return project_to_view(self.frames, "N", c.centerline_um, 0)

    def _release(self):
        p = self.params
        if self.kind == "bond":  # let the pulled-apart fibers go where they lie
            for st in [self.rig.grippers[g].open_to_um(p.opening_um) for g in self.grippers]:
                st.wait(check=self.control.checkpoint)
        current = self.checker.current_positions()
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



_G = GraspCycle
#: the steps in order, each with its limit (s of clock time plus computation, compiling kernels not
#: counted): motion steps from the longest travel at the approach speed with a margin; imaging steps
#: leave room for a few lost replies (1 s each) while the positions are read
FIBER_TABLE = (
    Step("acquire", _G._acquire, 15.0), Step("detect", _G._detect, 10.0), Step("choose", _G._choose, 20.0),
    Step("reconstruct", _G._reconstruct, 5.0), Step("grasp_points", _G._grasp_points, 2.0),
    Step("supervise", _G._supervise, 3600.0), Step("align", _G._align, 20.0), Step("reimage", _G._reimage, 15.0),
    Step("transfer", _G._transfer, 2.0), Step("plan", _G._plan, 5.0), Step("open", _G._open, 5.0),
    Step("approach", _G._approach, 30.0), Step("descend", _G._descend, 20.0), Step("close", _G._close, 10.0),
    Step("lift", _G._lift, 20.0), Step("verify", _G._verify, 15.0), Step("release", _G._release, 40.0),
)
BOND_TABLE = FIBER_TABLE[:14] + (Step("pull", _G._pull, 20.0),) + FIBER_TABLE[15:]

FIBER_STEPS = tuple(s.name for s in FIBER_TABLE)
BOND_STEPS = tuple(s.name for s in BOND_TABLE)
STEP_TIMEOUT_S = {s.name: s.limit_s for s in FIBER_TABLE + BOND_TABLE}
