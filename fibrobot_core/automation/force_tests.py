"""The test protocols run after a successful grasp (issue 17): checked, pausable and abortable steps
of the cycle, the same motion checks as its other moves, each with typed, recorded parameters.

- **bond shear** (:class:`BondShearParams`): N and S hold the primary fiber, W the secondary; the
  three lift the bond together, then W pulls at a set speed along the cycle's pull direction while
  the force on W's sensor and W's position are sampled, until the force falls past a share of its
  peak (the bond, or something, let go) or the displacement limit; the re-imaged secondary says
  whether the bond separated;
- **fiber tensile** (:class:`TensileParams`): N and S hold the lifted fiber; S pulls straight back
  (its own -y) at a strain rate over the free span between the jaws, measured from the 3D
  reconstruction (the arc length between the grasp points less the jaws' extent along the fiber),
  until the force drops (a break) or the strain limit.

Each test's curve is analysed by :mod:`fibrobot_core.analysis.force_curve` (from the curve and the
re-imaging, never from the simulator); on the simulated rig the simulator's truth is kept beside it.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from fibrobot_core.analysis.force_curve import CurveResult, Reimaging, analyze_curve, failure_mode, strength_role
from fibrobot_core.automation.force_acquisition import CurveRecorder, TestEnded, drop_or_limit
from fibrobot_core.automation.motion import Phase
from fibrobot_core.errors import BadInputError
from fibrobot_core.params import param

KINDS = ("bond-shear", "tensile")
MODE_OF_KIND = {"bond-shear": "bond", "tensile": "dry-fiber"}
SENSING = {"bond-shear": "W", "tensile": "S"}  # whose force sensor the test reads


@dataclass(frozen=True)
class BondShearParams:
    lift_um: float = param(100.0, unit="µm", min=0.0, max=1000.0, doc="N, S and W lift the bond this far first")
    speed_um_s: float = param(5.0, unit="µm/s", min=0.1, max=500.0, doc="W's pulling speed")
    limit_um: float = param(300.0, unit="µm", min=1.0, max=3000.0, doc="the most W pulls")
    drop_share: float = param(0.3, unit="", min=0.01, max=0.95,
                              doc="the test ends when the force falls below this share of its peak")
    min_peak_uN: float = param(100.0, unit="µN", min=1.0, max=1e6,
                               doc="a peak counts (for the drop) once at least this high")
    rate_hz: float = param(200.0, unit="Hz", min=10.0, max=2000.0, doc="force and positions sampled this often")
    baseline_s: float = param(0.3, unit="s", min=0.0, max=10.0, doc="sampled at rest before the pull (the baseline)")
    after_s: float = param(0.2, unit="s", min=0.0, max=10.0, doc="sampled after the test's end")


@dataclass(frozen=True)
class TensileParams:
    strain_rate_per_s: float = param(0.01, unit="1/s", min=1e-4, max=1.0,
                                     doc="S pulls at this strain rate of the free span")
    limit_strain: float = param(0.2, unit="", min=0.001, max=2.0, doc="the most S pulls, as a strain of the span")
    drop_share: float = param(0.3, unit="", min=0.01, max=0.95,
                              doc="the test ends when the force falls below this share of its peak")
    min_peak_uN: float = param(500.0, unit="µN", min=1.0, max=1e7,
                               doc="a peak counts (for the drop) once at least this high")
    rate_hz: float = param(200.0, unit="Hz", min=10.0, max=2000.0, doc="force and positions sampled this often")
    baseline_s: float = param(0.3, unit="s", min=0.0, max=10.0, doc="sampled at rest before the pull (the baseline)")
    after_s: float = param(0.2, unit="s", min=0.0, max=10.0, doc="sampled after the test's end")


PARAMS_OF_KIND = {"bond-shear": BondShearParams, "tensile": TensileParams}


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
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        a = self.analysis
        out = {"kind": self.kind, "sensor": self.sensor, "failure_mode": self.failure_mode, "why": self.why,
               "strength_role": self.strength_role, "ended": self.ended, "params": self.params,
               "peak_force_uN": None if a is None else _r(a.peak_force_uN),
               "stiffness_N_per_m": None if a is None else _r(a.stiffness_N_per_m),
               "displacement_at_break_um": None if a is None else _r(a.displacement_at_break_um),
               "work_to_break_nJ": None if a is None else _r(a.work_to_break_nJ),
               "span_um": _r(self.span_um), "width_um": _r(self.width_um), "rate_hz": _r(self.rate_hz),
               "max_skew_ms": _r(self.max_skew_ms), "samples": int(len(self.curve.get("t_s", ()))),
               "duration_s": _r(self.duration_s), "excluded": self.excluded, **self.extra}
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

    def __init__(self, kind: str, params=None):
        self.kind = kind
        self.params = params_for(kind, params)
        self.result: ForceTestResult | None = None

    @property
    def mode(self) -> str:
        return MODE_OF_KIND[self.kind]

    def sensor(self, rig):
        """The force sensor the test reads (the rig says clearly when its profile has none there)."""
        return rig.force_sensor_on(SENSING[self.kind])

    def before_close(self, cycle) -> None:
        """The sensor zeroed while the jaws hold nothing (the tare)."""
        self.sensor(cycle.rig).tare()

    def run(self, cycle) -> ForceTestResult:
        sim = getattr(cycle.bench, "simulation", None)
        failures_before = 0 if sim is None else len(sim.handling.mechanics.failures)
        w0 = time.perf_counter()
        result = (self._bond_shear if self.kind == "bond-shear" else self._tensile)(cycle)
        result.duration_s = result.duration_s or (time.perf_counter() - w0)
        if sim is not None:
            result.truth = simulated_truth(sim, SENSING[self.kind], failures_before)
        self.result = result
        return result

    # -- the protocols ---------------------------------------------------------------------------
    def _bond_shear(self, cycle) -> ForceTestResult:
        p: BondShearParams = self.params
        current = cycle.checker.current_positions()
        if p.lift_um > 0:  # the bond lifted off the glass by all three together
            from fibrobot_core.automation.motion import run_phase

            lift = Phase("test lift", {g: current[g] + np.array([0.0, 0.0, p.lift_um]) for g in cycle.grippers},
                         cycle.params.lift_speed_um_s)
            run_phase(cycle.rig, cycle.checker, lift, control=cycle.control)
            current = cycle.checker.current_positions()
        a = np.radians(cycle.params.pull_direction_deg)
        direction = np.array([np.sin(a), -np.cos(a), 0.0])  # in W's own frame
        pull = Phase("test pull", {"W": current["W"] + p.limit_um * direction}, p.speed_um_s)
        return self._instrumented(cycle, pull, "W", direction, p)

    def _tensile(self, cycle) -> ForceTestResult:
        p: TensileParams = self.params
        span = free_span_um(cycle)
        current = cycle.checker.current_positions()
        direction = np.array([0.0, -1.0, 0.0])  # S straight back along its own -y
        speed = p.strain_rate_per_s * span
        pull = Phase("test pull", {"S": current["S"] + p.limit_strain * span * direction}, speed)
        result = self._instrumented(cycle, pull, "S", direction, p, span_um=span)
        result.span_um = span
        return result

    def _instrumented(self, cycle, phase: Phase, mover: str, direction: np.ndarray, p, *, span_um=None):
        rig = cycle.rig
        sensor = self.sensor(rig)
        m = rig.manipulators[mover]
        moving = {f"{mover}.{n}": ax for n, ax, d in zip("xyz", (m.x, m.y, m.z), direction) if abs(d) > 1e-9}
        start = np.array(m.position_um())
        limit_um = float(np.linalg.norm(phase.targets[mover] - start))

        def displacement(rec: CurveRecorder) -> float:
            return _along(rec, moving, start, direction)

        rec = CurveRecorder(sensor, moving, rig.clock, rate_hz=p.rate_hz,
                            stop_when=drop_or_limit(p.drop_share, p.min_peak_uN, displacement, limit_um * 0.999))
        t0 = rig.clock.now()
        rec.sample_for(p.baseline_s, cycle.control.checkpoint)
        rec.ended = None
        cycle.checker.check(phase, cycle.checker.current_positions())
        for ax in (m.x, m.y, m.z):
            if ax.speed != phase.speed_um_s:
                ax.set_speed(phase.speed_um_s)
        statuses = m.move_to_um(tuple(phase.targets[mover]))
        try:
            check = rec.during(cycle.control.checkpoint)
            for st in statuses:
                st.wait(st.timeout_s + 5.0, check=check)
        except TestEnded:
            pass
        finally:
            for st in statuses:
                if not st.done:
                    st.axis.stop()
        ended = rec.ended or "the displacement limit was reached"
        rec.stop_when = None
        rec.sample_for(p.after_s, cycle.control.checkpoint)
        arrays = rec.arrays()
        arrays["displacement_um"] = _along_arrays(arrays, moving, start, direction)
        result = ForceTestResult(self.kind, asdict(p), sensor.name, arrays, ended=ended,
                                 rate_hz=rec.achieved_rate_hz, max_skew_ms=rec.max_skew_ms,
                                 duration_s=rig.clock.now() - t0, span_um=span_um)
        target = cycle.state.target
        result.width_um = None if target is None or not target.width_um else float(target.width_um)
        return result

    def judge(self, cycle, bond_separated: bool | None) -> None:
        """The curve analysed and the failure mode decided, with what the re-imaging showed."""
        r = self.result
        if r is None:
            return
        try:
            r.analysis = analyze_curve(r.curve["displacement_um"], r.curve["force_uN"], r.curve["t_s"],
                                       "bond-shear" if self.kind == "bond-shear" else "tensile")
        except BadInputError as exc:
            r.failure_mode, r.why = "unclear", f"the curve could not be read: {exc}"
            return
        reimaged = Reimaging(bond_separated=bond_separated) if self.kind == "bond-shear" else None
        r.failure_mode, r.why = failure_mode(r.analysis, r.kind, reimaged)
        r.strength_role = strength_role(r.failure_mode, r.kind)


def _along(rec: CurveRecorder, moving: dict, start: np.ndarray, direction: np.ndarray) -> float:
    d = 0.0
    for name in moving:
        k = "xyz".index(name.rsplit(".", 1)[1])
        d += (rec.positions_um[name][-1] - start[k]) * direction[k]
    return d


def _along_arrays(arrays: dict, moving: dict, start: np.ndarray, direction: np.ndarray) -> np.ndarray:
    d = np.zeros(len(arrays["t_s"]))
    for name in moving:
        k = "xyz".index(name.rsplit(".", 1)[1])
        d += (arrays[f"{name}_um"] - start[k]) * direction[k]
    return d


def free_span_um(cycle) -> float:
    """The free span of the fiber between N's and S's jaws: the arc length of the reconstructed fiber
    between the two grasp points, less the jaws' extent along the fiber (the profile's tip width)."""
    c = cycle.state.target
    points = cycle.state.points
    if c is None or len(points) < 2:
        raise BadInputError("the tensile test needs the fiber's reconstruction and both grasp points")
    line = np.asarray(c.centerline_um, dtype=float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    at = [int(np.argmin(np.linalg.norm(line - np.asarray(pt)[:3], axis=1))) for pt in points[:2]]
    jaw = float(cycle.rig.profile.gripper.tip_width_um)
    span = abs(arc[at[1]] - arc[at[0]]) - jaw
    if span <= 0:
        raise BadInputError(f"the grasp points are {abs(arc[at[1]] - arc[at[0]]):.0f} µm apart along the fiber, "
                            f"within the jaws' {jaw:g} µm: no free span to pull")
    return float(span)


def simulated_truth(sim, gripper: str, failures_before: int) -> dict:
    """The simulator's own account of the test (for scoring the measurement, never read by it)."""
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
    return out
