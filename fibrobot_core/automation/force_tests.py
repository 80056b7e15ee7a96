"""The test protocols run after a successful grasp (issue 17): checked, pausable and abortable steps
of the cycle, the same motion checks as its other moves, each with typed, recorded parameters.

- **bond shear** (:class:`BondShearParams`): N and S hold the primary fiber, W the secondary; the
  three lift the bond together, then W pulls at a set speed along the cycle's pull direction while
  the force on W's sensor and W's position are sampled, until the force falls past a share of its
  peak (the bond, or something, let go) or the displacement limit; the re-imaged secondary says
  whether the bond separated;
- **fiber tensile** (:class:`TensileParams`): N and S hold the lifted fiber; S pulls straight back
  (its own -y) at a strain rate over the free span between the jaws, measured from the 3D
  reconstruction (the arc length between the grasp points less the jaws' grasping section along the fiber),
  until the force drops (a break) or the strain limit.

Each test's curve is analysed by :mod:`fibrobot_core.analysis.force_curve` (from the curve and the
re-imaging, never from the simulator); on the simulated rig the simulator's truth is kept beside it.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from fibrobot_core.analysis.force_curve import (
    DEFAULT_CURVE,
    CurveResult,
    Reimaging,
    analyze_curve,
    bending_stiffness,
    failure_mode,
    strain_at_break,
    strength_role,
    stress_MPa,
)
from fibrobot_core.automation.force_acquisition import CurveRecorder, drop_or_limit, move_while_sampling
from fibrobot_core.automation.motion import Phase, run_phase
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.params import param

KINDS = ("bond-shear", "tensile", "bending")
MODE_OF_KIND = {"bond-shear": "bond", "tensile": "dry-fiber", "bending": "dry-fiber"}
SENSING = {"bond-shear": "W", "tensile": "S", "bending": "W"}  # whose force sensor the test reads
LOAD_PATH = {"bond-shear": ("W",), "tensile": ("N", "S"), "bending": ("W",)}  # the grippers that carry the load
EXTRA_MANIPULATORS = {"bending": ("W",)}  # calibrated beyond the mode's (the bending test's probe)
MIN_AXIS_SHARE = 0.5  # a pull more than 60° off the sensor's axis is refused
MIN_AXIS_SPEED_UM_S = 0.01  # an axis's share of a pull's speed is at least this (an MCS speed of 0 is full speed)
RANGE_SHARE = 0.9  # a test ends when its sensor reads this share of its range (the sensor is never overloaded)


# the fields every pull has (each protocol's dataclass declares them in its own order)
def _drop_share():
    return param(0.3, unit="", min=0.01, max=0.95,
                 doc="the test ends when the force falls below this share of its peak")


def _min_peak(default_uN: float):
    return param(default_uN, unit="µN", min=1.0, max=1e7, doc="a peak counts (for the drop) once at least this high")


def _rate():
    return param(200.0, unit="Hz", min=10.0, max=2000.0, doc="force and positions sampled this often")


def _baseline():
    return param(0.3, unit="s", min=0.0, max=10.0, doc="sampled at rest before the pull (the baseline)")


def _after():
    return param(0.2, unit="s", min=0.0, max=10.0, doc="sampled after the test's end")


@dataclass(frozen=True)
class BondShearParams:
    lift_um: float = param(100.0, unit="µm", min=0.0, max=1000.0, doc="N, S and W lift the bond this far first")
    speed_um_s: float = param(5.0, unit="µm/s", min=0.1, max=500.0, doc="W's pulling speed")
    limit_um: float = param(300.0, unit="µm", min=1.0, max=3000.0, doc="the most W pulls")
    drop_share: float = _drop_share()
    min_peak_uN: float = _min_peak(100.0)
    rate_hz: float = _rate()
    baseline_s: float = _baseline()
    after_s: float = _after()


@dataclass(frozen=True)
class TensileParams:
    strain_rate_per_s: float = param(0.01, unit="1/s", min=1e-4, max=1.0,
                                     doc="S pulls at this strain rate of the free span")
    limit_strain: float = param(0.2, unit="", min=0.001, max=2.0, doc="the most S pulls, as a strain of the span")
    drop_share: float = _drop_share()
    min_peak_uN: float = _min_peak(500.0)
    rate_hz: float = _rate()
    baseline_s: float = _baseline()
    after_s: float = _after()
    clear_um: float = param(200.0, unit="µm", min=0.0, max=2000.0,
                            doc="after a break S carries its piece this much further, for the re-imaging")


@dataclass(frozen=True)
class BendingParams:
    pretension_uN: float = param(200.0, unit="µN", min=0.0, max=1e5,
                                 doc="S first pulls the lifted fiber straight until its sensor reads this")
    straighten_limit_um: float = param(300.0, unit="µm", min=0.0, max=3000.0, doc="the most S pulls to straighten")
    clearance_um: float = param(60.0, unit="µm", min=5.0, max=1000.0,
                                doc="W's closed jaw starts this far beside the span's middle")
    deflection_um: float = param(40.0, unit="µm", min=1.0, max=500.0,
                                 doc="W pushes the span's middle this far past where it meets it")
    speed_um_s: float = param(5.0, unit="µm/s", min=0.1, max=500.0, doc="W's pushing speed")
    max_force_uN: float = param(10_000.0, unit="µN", min=1.0, max=1e6, doc="the push ends at this force")
    contact_uN: float = param(10.0, unit="µN", min=0.1, max=1e4,
                              doc="the jaw has met the fiber once the force reaches this")
    rate_hz: float = _rate()
    # a bending test's forces are small (tens of µN): a longer rest measures the sensor's drift well enough
    baseline_s: float = param(2.0, unit="s", min=0.0, max=30.0, doc="sampled at rest before the push (the baseline)")
    after_s: float = _after()


PARAMS_OF_KIND = {"bond-shear": BondShearParams, "tensile": TensileParams, "bending": BendingParams}


@dataclass
class ForceTestResult:
    kind: str
    params: dict
    sensor: str
    curve: dict[str, np.ndarray]  # t_s, force_uN, displacement_um, skew_s, one column per axis sampled (µm)
    analysis: CurveResult | None = None
    failure_mode: str = "unclear"
    why: str = ""
    strength_role: str = "excluded"
    span_um: float | None = None  # the free span (tensile), from the 3D reconstruction
    width_um: float | None = None  # the fiber's measured width
    ended: str | None = None  # why the test ended
    rate_hz: float = 0.0  # achieved
    max_skew_ms: float = 0.0
    duration_s: float = 0.0
    truth: dict | None = None  # the simulator's, on the simulated rig
    excluded: str | None = None  # the operator's reason
    reimaged: Reimaging | None = None  # what the images after the test showed
    interrupted: str | None = None  # what ended the cycle before the test's judgement (a stop, a fault): not judged
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        a = self.analysis
        out = {"kind": self.kind, "sensor": self.sensor, "failure_mode": self.failure_mode, "why": self.why,
               "strength_role": self.strength_role, "ended": self.ended, "params": self.params,
               "peak_force_uN": None if a is None else _r(a.peak_force_uN),
               "stiffness_N_per_m": None if a is None else _r(a.stiffness_N_per_m),
               "displacement_at_break_um": None if a is None else _r(a.displacement_at_break_um),
               "work_to_break_nJ": None if a is None else _r(a.work_to_break_nJ),
               "baseline_uN": None if a is None else _r(a.baseline_uN),  # a load at rest before the pull
               "span_um": _r(self.span_um), "width_um": _r(self.width_um), "rate_hz": _r(self.rate_hz),
               "max_skew_ms": _r(self.max_skew_ms), "samples": int(len(self.curve.get("t_s", ()))),
               "duration_s": _r(self.duration_s), "excluded": self.excluded, "interrupted": self.interrupted,
               **self.extra}
        if self.truth is not None:
            out["truth"] = self.truth
        return out


def _r(v, nd: int = 4):
    return None if v is None else round(float(v), nd)


def params_for(kind: str, params=None):
    if kind not in KINDS:
        raise BadInputError(f"test kind must be one of {', '.join(KINDS)}, got {kind!r}")
    cls = PARAMS_OF_KIND[kind]
    if params is None:
        return cls()
    if not isinstance(params, cls):
        raise BadInputError(f"a {kind} test takes {cls.__name__}, got {type(params).__name__}")
    return params


class ForceTest:
    """One test of ``kind`` with ``params``, run by the grasp cycle after its grasp (:meth:`run`)."""

    def __init__(self, kind: str, params=None, *, on_samples=None):
        """``on_samples(displacement_um, force_uN)``: the samples taken since the last call, at each poll
        of the move (a live plot), on the test's thread."""
        self.kind = kind
        self.params = params_for(kind, params)
        self.result: ForceTestResult | None = None
        self.on_samples = on_samples
        self.rig_compliance = None  # the last sensor check's (calibration.rig_compliance), set by the station

    @property
    def mode(self) -> str:
        return MODE_OF_KIND[self.kind]

    def sensor(self, rig):
        """The force sensor the test reads (the rig says clearly when its profile has none there)."""
        return rig.force_sensor_on(SENSING[self.kind])

    def budget_s(self, cycle) -> float:
        """The most the test can take at its speeds and limits (its step's time is extended by it)."""
        p = self.params
        rest = p.baseline_s + p.after_s + 10.0
        if self.kind == "bond-shear":
            m = cycle.params
            return rest + p.lift_um / m.lift_speed_um_s + p.limit_um / p.speed_um_s + m.pull_um / m.pull_speed_um_s
        m = cycle.params
        if self.kind == "bending":
            return (rest + p.straighten_limit_um / 5.0 + 2 * (p.clearance_um + p.deflection_um) / p.speed_um_s
                    + 4 * m.safe_height_um / m.approach_speed_um_s + 30.0)
        return rest + p.limit_strain / p.strain_rate_per_s + p.clear_um / m.pull_speed_um_s + 2 * m.lift_um / \
            m.lift_speed_um_s + 5.0

    def before_close(self, cycle) -> None:
        """The sensors the test reads zeroed while the jaws hold nothing (the tare): its own, and S's too for a
        bending test (S's reading decides when the span is straight)."""
        self.sensor(cycle.rig).tare()
        if self.kind == "bending" and self.params.pretension_uN > 0:
            cycle.rig.force_sensor_on("S").tare()

    def run(self, cycle) -> ForceTestResult:
        sim = getattr(cycle.bench, "simulation", None)
        failures_before = 0 if sim is None else len(sim.handling.mechanics.failures)
        w0 = time.perf_counter()
        self.result = None  # set as soon as the curve is sampled: a stop or a fault after it keeps the curve
        try:
            self.result = {"bond-shear": self._bond_shear, "tensile": self._tensile,
                           "bending": self._bending}[self.kind](cycle)
        finally:
            result = self.result
            if result is not None:
                result.duration_s = result.duration_s or (time.perf_counter() - w0)
                if sim is not None:
                    result.truth = simulated_truth(sim, SENSING[self.kind], failures_before)
        return result

    def interrupted(self, why: str) -> ForceTestResult | None:
        """The test as far as it came when its cycle ended without judging it (``why``: the stop or the
        fault): its curve so far kept, nothing concluded from it (``unclear``, out of the statistics)."""
        r = self.result
        if r is None:
            return None
        r.interrupted = r.interrupted or why
        r.failure_mode, r.strength_role = "unclear", "excluded"
        r.why = f"the test did not finish ({r.interrupted}): its curve so far is kept, not judged"
        return r

    # -- the protocols ---------------------------------------------------------------------------
    def _bond_shear(self, cycle) -> ForceTestResult:
        p: BondShearParams = self.params
        current = cycle.checker.current_positions()
        if p.lift_um > 0:  # the bond lifted off the glass by all three together
            lift = Phase("test lift", {g: current[g] + np.array([0.0, 0.0, p.lift_um]) for g in cycle.grippers},
                         cycle.params.lift_speed_um_s)
            run_phase(cycle.rig, cycle.checker, lift, control=cycle.control)
            current = cycle.checker.current_positions()
        direction = secondary_direction(cycle)
        # the taut secondary's line in 3D (the bond may sit higher or lower than W's grasp point): the force acts
        # along it, and W's travel is read along it; W itself moves in the glass plane
        line = secondary_direction(cycle, in_plane=False)
        # the sensor reads along W's own +y; the secondary pulls W's jaws back along it (-line)
        share = float(-line[1])
        if share < MIN_AXIS_SHARE:
            raise BadInputError(f"the secondary runs {np.degrees(np.arccos(np.clip(share, -1, 1))):.0f}° off W's "
                                f"force sensor axis (more than {np.degrees(np.arccos(MIN_AXIS_SHARE)):.0f}°): its pull "
                                "would not be read; turn the stage so the secondary runs along W")
        pull = Phase("test pull", {"W": current["W"] + p.limit_um * direction}, p.speed_um_s)
        result = self._instrumented(cycle, pull, "W", direction, p, axis_share=share, along=line)
        # the secondary pulled clear of the bond (the re-imaging must see it moved), as the cycle's pull would
        done = float(result.curve["displacement_um"][-1]) if len(result.curve["displacement_um"]) else 0.0
        rest = cycle.params.pull_um - done
        if rest > 1.0:
            now = cycle.checker.current_positions()
            clear = Phase("pull clear", {"W": now["W"] + rest * direction}, cycle.params.pull_speed_um_s)
            run_phase(cycle.rig, cycle.checker, clear, control=cycle.control)
        result.extra["pull_off_axis_deg"] = round(float(np.degrees(np.arccos(np.clip(share, -1.0, 1.0)))), 2)
        return result

    def _tensile(self, cycle) -> ForceTestResult:
        p: TensileParams = self.params
        span = free_span_um(cycle)
        current = cycle.checker.current_positions()
        direction = chord_direction(cycle)  # S away from N along the span, in the glass plane
        line = chord_direction(cycle, in_plane=False)  # the span's line in 3D: the force's, and the travel's read
        share = float(-line[1])  # the span pulls S's jaws back towards N; the sensor reads along S's +y
        if share < MIN_AXIS_SHARE:
            raise BadInputError(f"the span runs {np.degrees(np.arccos(np.clip(share, -1, 1))):.0f}° off S's force "
                                "sensor axis: its pull would not be read; turn the stage so the fiber runs along S")
        speed = p.strain_rate_per_s * span
        pull = Phase("test pull", {"S": current["S"] + p.limit_strain * span * direction}, speed)
        before_pull = np.array(cycle.rig.manipulators["S"].position_um())
        result = self._instrumented(cycle, pull, "S", direction, p, span_um=span, axis_share=share, along=line)
        result.span_um = span
        result.extra["pull_off_axis_deg"] = round(float(np.degrees(np.arccos(np.clip(share, -1.0, 1.0)))), 2)
        if result.ended and "fell" in result.ended:  # something let go: where the fiber broke, from the images
            self._look_at_the_break(cycle, result, direction, before_pull)
        return result

    def _look_at_the_break(self, cycle, result: ForceTestResult, direction: np.ndarray, before_pull) -> None:
        """S carries its piece clear, both jaws lower the pieces onto the glass, the views are taken and
        the break located along the fiber; then the jaws lift again (the cycle's verify sees the fiber up)."""
        from fibrobot_core.automation.break_location import locate_break, path_between

        p: TensileParams = self.params
        lift = cycle.params.lift_um
        now = cycle.checker.current_positions()
        if p.clear_um > 0:
            run_phase(cycle.rig, cycle.checker, Phase("pull clear", {"S": now["S"] + p.clear_um * direction},
                                                      cycle.params.pull_speed_um_s), control=cycle.control)
            now = cycle.checker.current_positions()
        down = Phase("lower to look", {g: now[g] - np.array([0.0, 0.0, lift]) for g in ("N", "S")},
                     cycle.params.lift_speed_um_s)
        run_phase(cycle.rig, cycle.checker, down, control=cycle.control)
        images = cycle._grab("after the break")
        up = Phase("lift again", {g: now[g] for g in ("N", "S")}, cycle.params.lift_speed_um_s)
        try:
            moved_own = np.array(cycle.rig.manipulators["S"].position_um()) - before_pull
            frames = cycle.frames
            ref = np.asarray(cycle.state.points[1], dtype=float)[:3]
            ref_s = frames.transfer(ref, "N", "S")[0]
            moved_n = frames.transfer(ref_s + moved_own * np.array([1.0, 1.0, 0.0]), "S", "N")[0] - ref
            pts, arc = path_between(cycle.state.target.centerline_um, cycle.state.points[0], cycle.state.points[1])
            from fibrobot_core.automation.targets import project_to_view

            loc = locate_break(cycle.state.before[0], images[0], project_to_view(frames, "N", pts, 0),
                               project_to_view(frames, "N", pts + moved_n, 0), arc,
                               float(cycle.rig.profile.gripper.grasp_length_um))
            result.extra["break"] = loc.to_dict()
            result.reimaged = Reimaging(fiber_continuous_between_jaws=False,
                                        break_distance_from_jaw_um=loc.distance_from_jaw_um)
        except BadInputError as exc:
            result.extra["break"] = {"not_located": str(exc)}
        finally:
            run_phase(cycle.rig, cycle.checker, up, control=cycle.control)

    def _bending(self, cycle) -> ForceTestResult:
        """S draws the lifted fiber straight; W's closed jaw comes beside the span's middle at the fiber's height
        and pushes it across by the deflection; W goes back where it was."""
        from fibrobot_core.hardware.grippers import wait_grips

        p: BendingParams = self.params
        rig = cycle.rig
        if "W" not in cycle.frames or "W" not in rig.manipulators:
            raise BadInputError("a bending test pushes with W's closed jaw: calibrate manipulator W first")
        if p.pretension_uN > 0:
            self._straighten(cycle, p)
        span = free_span_um(cycle)
        w_start = np.array(rig.manipulators["W"].position_um())
        wait_grips([rig.grippers["W"].close()], check=cycle.control.checkpoint)  # the probe: W's jaws, closed
        # the span's middle as it hangs now: the grasp points, lifted with the jaws
        lifted = np.array([0.0, 0.0, cycle.params.lift_um])
        mid = (np.asarray(cycle.state.points[0], dtype=float)[:3] + np.asarray(cycle.state.points[1])[:3]) / 2 + lifted
        # at the height of the holding jaws (the span hangs between their bottoms), not of the fiber's arc
        jaws = np.vstack([cycle.state.tips["N"], cycle.frames.transfer(cycle.state.tips["S"], "S", "N")[0]])
        mid[2] = float(jaws[:, 2].mean()) + cycle.params.lift_um + cycle.params.jaw_bottom_below_fiber_um
        mid_w = cycle.frames.transfer(mid, "N", "W")[0]
        # W pushes square to the span (in the glass plane, away from W's side); its sensor reads along its +y
        ends = cycle.frames.transfer(np.vstack([np.asarray(q, dtype=float)[:3] for q in cycle.state.points[:2]]),
                                     "N", "W")
        u = ends[1, :2] - ends[0, :2]
        u /= max(float(np.linalg.norm(u)), 1e-9)
        across = np.array([-u[1], u[0], 0.0])
        if across[1] < 0:
            across = -across
        if across[1] < MIN_AXIS_SHARE:
            raise BadInputError(f"the span runs {np.degrees(np.arccos(np.clip(across[1], -1, 1))):.0f}° off square to "
                                "W's force sensor axis: its push would not be read; turn the stage first")
        tip = mid_w - p.clearance_um * across - np.array([0.0, 0.0, cycle.params.jaw_bottom_below_fiber_um])
        beside = cycle.frames.command_for_tip("W", tip)
        current = cycle.checker.current_positions()
        up = cycle.checker.glass_safe_position("W", current["W"])
        over = cycle.checker.glass_safe_position("W", beside)
        m = cycle.params
        for name, target, speed in (("probe up", up, m.approach_speed_um_s), ("probe over", over,
                                                                              m.approach_speed_um_s),
                                    ("probe down", beside, m.final_speed_um_s)):
            run_phase(rig, cycle.checker, Phase(name, {"W": target}, speed), control=cycle.control)
        reach = 2 * p.clearance_um + p.deflection_um  # the fiber may lie farther than planned; never farther than this
        push = Phase("test push", {"W": beside + reach * across}, p.speed_um_s)
        result = self._instrumented(cycle, push, "W", across, p, span_um=span, axis_share=-float(across[1]),
                                    drop=False, max_uN=p.max_force_uN, deflect_um=(p.contact_uN, p.deflection_um))
        result.span_um = span
        result.extra["push_off_axis_deg"] = round(float(np.degrees(np.arccos(np.clip(across[1], -1.0, 1.0)))), 2)
        back = cycle.checker.current_positions()["W"]
        for name, target, speed in (("probe back", beside, p.speed_um_s * 4),
                                    ("probe up", cycle.checker.glass_safe_position("W", back), m.approach_speed_um_s),
                                    ("probe home", cycle.checker.glass_safe_position("W", w_start),
                                     m.approach_speed_um_s), ("probe down", w_start, m.approach_speed_um_s)):
            run_phase(rig, cycle.checker, Phase(name, {"W": target}, speed), control=cycle.control)
        return result

    def _straighten(self, cycle, p: BendingParams) -> None:
        """S pulls back along the span until its sensor reads the pretension (or its limit): the span straight."""
        sensor = cycle.rig.force_sensor_on("S")
        direction = chord_direction(cycle)
        now = cycle.checker.current_positions()
        phase = Phase("straighten", {"S": now["S"] + p.straighten_limit_um * direction}, 20.0)
        cycle.checker.check(phase, now)
        rec = CurveRecorder(sensor, {}, cycle.rig.clock, rate_hz=min(p.rate_hz, float(sensor.max_rate_hz)),
                            stop_when=lambda r: "straight" if r.force_uN[-1] >= p.pretension_uN else None)
        m = cycle.rig.manipulators["S"]
        for ax in (m.x, m.y, m.z):
            ax.set_speed(phase.speed_um_s)
        move_while_sampling(m.move_to_um(tuple(phase.targets["S"])), rec, cycle.control.checkpoint)

    def _instrumented(self, cycle, phase: Phase, mover: str, direction: np.ndarray, p, *, span_um=None,
                      axis_share: float = 1.0, drop: bool = True, max_uN: float | None = None,
                      deflect_um: tuple[float, float] | None = None, along: np.ndarray | None = None):
        """``phase`` moved while force and positions are sampled; ``axis_share``: the share of the pull's force
        along the sensor's axis (the force reported is the sensor's reading over it); ``along``: the line the
        force acts along, on which the travel is read (default: the move's ``direction``)."""
        rig = cycle.rig
        sensor = self.sensor(rig)
        m = rig.manipulators[mover]
        moving = {f"{mover}.{n}": ax for n, ax, d in zip("xyz", (m.x, m.y, m.z), direction) if abs(d) > 1e-9}
        start = np.array(m.position_um())
        limit_um = float(np.linalg.norm(phase.targets[mover] - start))
        read_along = direction if along is None else np.asarray(along, dtype=float)
        limit_um *= abs(float(read_along @ direction))  # (the move's end, as read along the force's line)

        def displacement(rec: CurveRecorder) -> float:
            return _along(rec, moving, start, read_along)

        rate = min(p.rate_hz, float(getattr(sensor, "max_rate_hz", 0.0) or p.rate_hz))  # what the sensor allows
        most = RANGE_SHARE * sensor.range_uN if max_uN is None else min(max_uN * abs(axis_share),
                                                                           RANGE_SHARE * sensor.range_uN)
        if drop:
            stop_when = drop_or_limit(p.drop_share, p.min_peak_uN, displacement, limit_um * 0.999, max_uN=most)
        else:  # a push: its displacement and its force end it
            stop_when = drop_or_limit(0.0, float("inf"), displacement, limit_um * 0.999, max_uN=most)
        if deflect_um is not None:  # a push ends a set deflection past where it met the fiber
            stop_when = _past_contact(stop_when, displacement, *deflect_um)
        rec = CurveRecorder(sensor, moving, rig.clock, rate_hz=rate,
                            stop_when=stop_when if axis_share > 0 else _pushing(stop_when))
        t0 = rig.clock.now()
        shown = [0]

        def show(at_least: int = 5) -> None:  # the new samples to whoever plots them
            if self.on_samples is not None and len(rec.t_s) - shown[0] >= at_least:
                k = shown[0]
                shown[0] = len(rec.t_s)
                d = [_along_at(rec, moving, start, read_along, j) for j in range(k, shown[0])]
                self.on_samples(np.asarray(d), np.asarray(rec.force_uN[k:shown[0]]) / axis_share)

        def checkpoint() -> None:  # the cycle's checkpoint, and the samples so far shown
            cycle.control.checkpoint()
            show()

        def result(ended: str) -> ForceTestResult:
            return self._curve_result(rec, p, sensor.name, moving, start, read_along, axis_share, ended,
                                      rig.clock.now() - t0, span_um, cycle)

        try:
            rec.sample_for(p.baseline_s, cycle.control.checkpoint)
            rec.ended = None
            cycle.checker.check(phase, cycle.checker.current_positions())
            # each axis at its share of the speed: the jaw travels along the pull's line (at one speed each, a
            # pull off the axes would go at 45° until its shorter leg is done)
            for ax, share in zip((m.x, m.y, m.z), np.abs(direction)):
                speed = max(phase.speed_um_s * float(share), MIN_AXIS_SPEED_UM_S)
                if ax.speed != speed:
                    ax.set_speed(speed)
            move_while_sampling(m.move_to_um(tuple(phase.targets[mover])), rec, checkpoint)
            ended = rec.ended or "the displacement limit was reached"
            rec.stop_when = None
            rec.sample_for(p.after_s, cycle.control.checkpoint)
        except FibrobotError as exc:  # a stop, an abort or a fault on the way: the samples so far kept
            why = f"stopped: {cycle.control.abort_reason}" if cycle.control.aborted else f"{type(exc).__name__}: {exc}"
            self.result = result(f"{why} (during the test, after {len(rec.t_s)} samples)")
            self.result.interrupted = why
            try:
                show(at_least=1)
            except FibrobotError:
                pass
            raise
        show(at_least=1)
        self.result = result(ended)
        return self.result

    def _curve_result(self, rec: CurveRecorder, p, sensor_name: str, moving: dict, start: np.ndarray,
                      direction: np.ndarray, axis_share: float, ended: str, duration_s: float, span_um,
                      cycle) -> ForceTestResult:
        """The test's result from the samples taken (its curve: force along the pull against the displacement along
        ``direction``, the force's line)."""
        arrays = rec.arrays()
        arrays["displacement_um"] = _along_arrays(arrays, moving, start, direction)
        if axis_share != 1.0:  # the sensor's own reading kept beside the pull's force
            arrays["sensor_uN"] = arrays["force_uN"]
            arrays["force_uN"] = arrays["sensor_uN"] / axis_share
        result = ForceTestResult(self.kind, asdict(p), sensor_name, arrays, ended=ended,
                                 rate_hz=rec.achieved_rate_hz, max_skew_ms=rec.max_skew_ms,
                                 duration_s=duration_s, span_um=span_um)
        target = cycle.state.target
        result.width_um = None if target is None or not target.width_um else float(target.width_um)
        return result

    def _compliance(self, cycle, r: ForceTestResult) -> float | None:
        """The give of the test's load path (µm per µN), subtracted from its displacement: the grippers' and
        their sensors' as the last sensor check measured them, else the sensor's own from its calibration."""
        path = self.rig_compliance.of(LOAD_PATH[self.kind]) if self.rig_compliance is not None else None
        if path is not None:
            r.extra["rig_compliance"] = {"check": self.rig_compliance.created, "grippers": list(LOAD_PATH[self.kind]),
                                         "um_per_uN": path}
            r.extra["sensor_check"] = self.rig_compliance.created
            r.extra["sensor_compliance_subtracted"] = True
            return path
        k_sensor = getattr(getattr(self.sensor(cycle.rig), "calibration", None), "stiffness_N_per_m", None)
        r.extra["sensor_compliance_subtracted"] = bool(k_sensor)
        return None if not k_sensor else 1.0 / k_sensor  # the sensor's own deflection, µm per µN

    @staticmethod
    def _at_break(r: ForceTestResult) -> None:
        """Strain at break over the free span, and the strength as a stress over the cross-section estimated from
        the fiber's measured width (a collapsed ribbon: thickness = ratio x width, analysis.force_curve)."""
        if r.span_um and r.analysis.stiffness_N_per_m:
            try:
                r.extra["strain_at_break"] = _r(strain_at_break(r.analysis, r.span_um), 6)
            except BadInputError:
                pass
        if r.width_um:
            r.extra["stress_MPa"] = _r(stress_MPa(r.analysis.peak_force_uN, r.width_um), 3)
            r.extra["cross_section"] = (f"ribbon: {DEFAULT_CURVE.ribbon_thickness_ratio:g} x width thick "
                                        "(assumed), width measured")

    def judge(self, cycle, bond_separated: bool | None) -> None:
        """The curve analysed and the failure mode decided, with what the re-imaging showed."""
        r = self.result
        if r is None:
            return
        compliance = self._compliance(cycle, r)
        try:
            r.analysis = analyze_curve(r.curve["displacement_um"], r.curve["force_uN"], r.curve["t_s"], self.kind,
                                       system_compliance_um_per_uN=compliance)
        except BadInputError as exc:
            r.failure_mode, r.why = "unclear", f"the curve could not be read: {exc}"
            return
        # the secondary's far end moved with W: the bond let go and the secondary is whole from W's jaw through
        # the bond's place (had it broken on the way, its far end would lie where it was)
        reimaged = (Reimaging(bond_separated=bond_separated, fiber_continuous_between_jaws=True if bond_separated
                              else None) if self.kind == "bond-shear" else r.reimaged)
        r.failure_mode, r.why = failure_mode(r.analysis, r.kind, reimaged)
        r.strength_role = strength_role(r.failure_mode, r.kind)
        if self.kind == "tensile" and r.failure_mode in ("fiber broke", "fiber broke at the jaw"):
            self._at_break(r)
        if self.kind == "bending" and r.analysis.stiffness_N_per_m and r.span_um:
            # a clamped-clamped beam loaded at its middle: EI = k L^3 / 192 (measurements.md)
            r.extra["bending_EI_Nm2"] = bending_stiffness([r.analysis.stiffness_N_per_m], [1.0], r.span_um, "clamped")


def _past_contact(stop_when, displacement, contact_uN: float, deflection_um: float):
    """``stop_when``, and the end ``deflection_um`` past where the force first reached ``contact_uN``."""
    met = []

    def past(rec: CurveRecorder) -> str | None:
        d = displacement(rec)
        if not met and rec.force_uN[-1] >= contact_uN:
            met.append(d)
        if met and d - met[0] >= deflection_um:
            return f"the fiber was pushed {deflection_um:g} µm past where the jaw met it ({met[0]:.1f} µm)"
        return stop_when(rec)
    return past


def _pushing(stop_when):
    """``stop_when`` for a push, whose sensor reads compression negative."""
    def flipped(rec: CurveRecorder) -> str | None:
        rec.force_uN[-1] = -rec.force_uN[-1]
        try:
            return stop_when(rec)
        finally:
            rec.force_uN[-1] = -rec.force_uN[-1]
    return flipped


def _along(rec: CurveRecorder, moving: dict, start: np.ndarray, direction: np.ndarray) -> float:
    d = 0.0
    for name in moving:
        k = "xyz".index(name.rsplit(".", 1)[1])
        d += (rec.positions_um[name][-1] - start[k]) * direction[k]
    return d


def _along_at(rec: CurveRecorder, moving: dict, start: np.ndarray, direction: np.ndarray, j: int) -> float:
    """The displacement along the pull at sample ``j`` (the position read just after its force)."""
    d = 0.0
    for name in moving:
        k = "xyz".index(name.rsplit(".", 1)[1])
        d += (rec.positions_um[name][j + 1] - start[k]) * direction[k]
    return d


def _along_arrays(arrays: dict, moving: dict, start: np.ndarray, direction: np.ndarray) -> np.ndarray:
    d = np.zeros(len(arrays["t_s"]))
    for name in moving:
        k = "xyz".index(name.rsplit(".", 1)[1])
        d += (arrays[f"{name}_um"] - start[k]) * direction[k]
    return d


def secondary_direction(cycle, *, in_plane: bool = True) -> np.ndarray:
    """W's pull in its own frame: along the secondary, from the bond point towards W's grasp point (away
    from the bond), in the glass plane (``in_plane=False``: the line in 3D, as the taut secondary runs);
    the cycle's pull direction when the bond point is not known."""
    c = cycle.state.target
    points = cycle.state.points
    if c is not None and c.bond_point_um is not None and len(points) >= 3:
        frames = cycle.frames
        w = frames.transfer(np.asarray(points[2], dtype=float), "N", "W")[0]
        b = frames.transfer(np.asarray(c.bond_point_um, dtype=float), "N", "W")[0]
        d = np.array([w[0] - b[0], w[1] - b[1], 0.0 if in_plane else w[2] - b[2]])
        if np.linalg.norm(d[:2]) > 1.0:
            return d / np.linalg.norm(d)
    a = np.radians(cycle.params.pull_direction_deg)
    return np.array([np.sin(a), -np.cos(a), 0.0])


def chord_direction(cycle, *, in_plane: bool = True) -> np.ndarray:
    """S's pull in its own frame: from N's grasp point towards S's, in the glass plane (``in_plane=False``:
    the line in 3D)."""
    points = cycle.state.points
    n = cycle.frames.transfer(np.asarray(points[0], dtype=float), "N", "S")[0]
    s = cycle.frames.transfer(np.asarray(points[1], dtype=float), "N", "S")[0]
    d = np.array([s[0] - n[0], s[1] - n[1], 0.0 if in_plane else s[2] - n[2]])
    if np.linalg.norm(d[:2]) <= 1.0:
        return np.array([0.0, -1.0, 0.0])
    return d / np.linalg.norm(d)


def free_span_um(cycle) -> float:
    """The free span of the fiber between N's and S's jaws: the arc length of the reconstructed fiber
    between the two grasp points, less the jaws' grasping section along the fiber (the profile's
    ``grasp_length_um``: the fiber inside it is clamped, half of it each side of a grasp point)."""
    c = cycle.state.target
    points = cycle.state.points
    if c is None or len(points) < 2:
        raise BadInputError("the tensile test needs the fiber's reconstruction and both grasp points")
    line = np.asarray(c.centerline_um, dtype=float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    at = [int(np.argmin(np.linalg.norm(line - np.asarray(pt)[:3], axis=1))) for pt in points[:2]]
    jaw = float(cycle.rig.profile.gripper.grasp_length_um)
    span = abs(arc[at[1]] - arc[at[0]]) - jaw
    if span <= 0:
        raise BadInputError(f"the grasp points are {abs(arc[at[1]] - arc[at[0]]):.0f} µm apart along the fiber, "
                            f"within the jaws' {jaw:g} µm: no free span to pull")
    return float(span)


def simulated_truth(sim, gripper: str, failures_before: int) -> dict:
    """The simulator's own account of the test (for scoring the measurement, never read by it): its
    ``failure_mode`` is the mechanism (what failed: the span, the fiber at a jaw's squeeze, the bond, a jaw's
    grip); a fiber break's ``break_distance_from_jaw_um`` is where it truly happened, and
    ``standard_failure_mode`` the standard's category for that place (:func:`standard_category`)."""
    mech = sim.handling.mechanics
    key = mech.loaded_by.get(gripper)
    chain = None if key is None else mech.chains.get(key)
    failures = mech.failures[failures_before:]
    if chain is None:
        return {"failure_mode": "nothing loaded", "peak_force_uN": 0.0}
    if failures:
        mode = failures[-1].kind
    elif chain.slips:
        mode = "jaw slipped"
    else:
        mode = "nothing broke within the limit"
    out = {"failure_mode": mode, "peak_force_uN": round(chain.peak_uN, 3),
           "stiffness_N_per_m": round(chain.stiffness_N_per_m, 4), "rig_stiffness_N_per_m": round(chain.rig_N_per_m, 4),
           "length_um": round(chain.length_um, 2), "slips": chain.slips}
    if chain.bending_EI_Nm2 is not None:
        out["bending_EI_Nm2"] = chain.bending_EI_Nm2
    broke = failures[-1] if failures else None
    if broke is not None and broke.fiber is not None and chain.kind == "tensile":
        material = mech.fibers[broke.fiber]  # the fiber's true cross-section and modulus
        out["stress_MPa"] = round(broke.force_uN / material.area_um2, 3)
        out["strain_at_break"] = round(broke.force_uN / material.area_um2 / (material.modulus_GPa * 1e3), 6)
    out["standard_failure_mode"] = mode
    if broke is not None and broke.arc_um is not None and broke.fiber is not None:
        jaws = [h.arc_um for h in mech.holds.values() if h.fiber == broke.fiber]
        if jaws:
            d = max(0.0, min(abs(broke.arc_um - a) for a in jaws) - mech.jaw_length_um / 2)
            out["break_distance_from_jaw_um"] = round(d, 2)
            out["standard_failure_mode"] = standard_category(mode, d)
    return out


def standard_category(mechanism: str, distance_from_jaw_um: float, *, params=None) -> str:
    """The standard's name for a fiber break that happened ``distance_from_jaw_um`` from the nearer jaw's
    edge, whatever broke it (``mechanism``, the simulator's: the span's weakest place, or the fiber the jaw
    squeezed): within the rule's distance (``jaw_break_distance_um``, 50 µm) a break at the jaw, excluded from
    the strength statistics; farther, a fiber break.  Other modes keep their names."""
    if mechanism not in ("fiber broke", "fiber broke at the jaw"):
        return mechanism
    rule = (params or DEFAULT_CURVE).jaw_break_distance_um
    return "fiber broke at the jaw" if distance_from_jaw_um <= rule else "fiber broke"
