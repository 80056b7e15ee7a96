"""The sensor check before a session: tares, and each gripper pushed against the reference force sensor.

With the rig's ``[force_reference]`` (:mod:`fibrobot_core.hardware.profile_reference`): the grippers
out of the way, the stage brings the reference under them (its taught position); then for each
gripper in turn, its jaws closed, it goes to its taught approach point beside the reference and
moves along its own +y while the reference's force and its own position are sampled together
(:class:`~fibrobot_core.automation.force_acquisition.CurveRecorder`), until the reference reads the
set force; it holds there while its own sensor (if it has one) and the reference are read side by
side; it goes back.  The slope of force against travel, fitted where the contact is established
(20-90 % of the push's force), is the gripper's load path in series with the reference:
``1/k = C_gripper + 1/k_reference`` (:mod:`fibrobot_core.calibration.rig_compliance`).

Every move is checked by the motion checker, and the cycle's checkpoint (pause, abort, STOP ALL)
is polled between samples.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np

from fibrobot_core.automation.force_acquisition import CurveRecorder, drop_or_limit, move_while_sampling
from fibrobot_core.automation.motion import Phase, run_phase
from fibrobot_core.calibration.rig_compliance import GripperCompliance, RigCompliance, SensorTare
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.hardware.force_sensors import ForceSample

FIT_SHARES = (0.2, 0.9)  # the slope is fitted between these shares of the push's peak force
HOLD_SAMPLES = 20  # readings of both sensors at the hold (the sensor check)
TARE_SAMPLES = 20


class ReferenceForce:
    """The reference's force in the glass plane: its one sensor's reading, or the magnitude of its two
    axes' (read one after the other, the sample stamped from the first query's sending to the last's reply)."""

    attached_to = "reference"

    def __init__(self, sensors: list):
        self.sensors = list(sensors)
        self.name = " + ".join(s.name for s in self.sensors)
        self.range_uN = min(float(s.range_uN) for s in self.sensors)
        self.max_rate_hz = min(float(s.max_rate_hz) for s in self.sensors)

    def read(self) -> ForceSample:
        samples = [s.read() for s in self.sensors]
        value = samples[0].force_uN if len(samples) == 1 else float(np.hypot(*[s.force_uN for s in samples]))
        return ForceSample(value, samples[0].t_sent_s, samples[-1].t_received_s)

    def tare(self) -> None:
        for s in self.sensors:
            s.tare()


@dataclass
class ReferencePush:
    gripper: str
    stiffness_N_per_m: float
    fit_rms_uN: float
    samples: int
    peak_uN: float
    sensor: str | None
    sensor_ratio: float | None
    curve: dict


def fit_contact_slope(displacement_um, force_uN, shares: tuple[float, float] = FIT_SHARES) -> tuple[float, float, int]:
    """(slope N/m, rms residual µN, samples) of force against displacement where the force is between
    ``shares`` of its peak (the contact established, short of the push's end)."""
    d, f = np.asarray(displacement_um, dtype=float), np.asarray(force_uN, dtype=float)
    peak = float(f.max()) if f.size else 0.0
    if peak <= 0:
        raise BadInputError("the reference felt nothing: check its taught position and that the gripper reaches it")
    i_peak = int(np.argmax(f))
    use = np.flatnonzero((f[:i_peak + 1] >= shares[0] * peak) & (f[:i_peak + 1] <= shares[1] * peak))
    if use.size < 5:
        raise BadInputError(f"the push against the reference has {use.size} samples on its slope (5 at least "
                            "needed): push more slowly, or sample faster")
    slope, intercept = np.polyfit(d[use], f[use], 1)
    rms = float(np.sqrt(np.mean((f[use] - (slope * d[use] + intercept)) ** 2)))
    if slope <= 0:
        raise BadInputError(f"the push against the reference gave a slope of {slope:.1f} N/m: the force did not "
                            "rise with the travel")
    return float(slope), rms, int(use.size)


def own_sensor(rig, gripper: str):
    return next((s for s in rig.force_sensors.values() if s.attached_to == gripper), None)


def reference_of(rig, spec) -> ReferenceForce:
    missing = [n for n in spec.sensors if n not in rig.force_sensors]
    if missing:
        raise BadInputError(f"the reference's sensor {missing[0]!r} is not connected ([force_reference] sensors)")
    return ReferenceForce([rig.force_sensors[n] for n in spec.sensors])


def tare_all(rig, sensors) -> list[SensorTare]:
    """Each sensor read unloaded, tared, and read again (its noise)."""
    out = []
    for s in sensors:
        before = float(np.mean([s.read().force_uN for _ in range(5)]))
        s.tare()
        after = [s.read().force_uN for _ in range(TARE_SAMPLES)]
        out.append(SensorTare(s.name, round(before, 2), round(float(np.std(after)), 3)))
    return out


def push_reference(rig, checker, spec, gripper: str, motion, check) -> ReferencePush:
    """``gripper``'s closed jaw pushed against the reference from its taught approach point; it ends where it
    began (the jaws as they were)."""
    from fibrobot_core.hardware.grippers import wait_grips

    if gripper not in spec.approach_um:
        raise BadInputError(f"no approach point taught for {gripper} ([force_reference.approach] {gripper} = "
                            "[x, y, z], its position with its closed jaw just short of the reference)")
    reference = reference_of(rig, spec)
    m = rig.manipulators[gripper]
    start = np.array(m.position_um())
    approach = np.array(spec.approach_um[gripper], dtype=float)
    jaws = rig.grippers.get(gripper)
    opening = None if jaws is None else float(jaws.opening_um())
    if jaws is not None:
        wait_grips([jaws.close()], check=check)
    for name, target, speed in (("to the reference: up", checker.glass_safe_position(gripper, start),
                                 motion.approach_speed_um_s),
                                ("to the reference: over", checker.glass_safe_position(gripper, approach),
                                 motion.approach_speed_um_s),
                                ("to the reference: down", approach, motion.final_speed_um_s)):
        run_phase(rig, checker, Phase(name, {gripper: target}, speed), control=_Control(check))
    direction = np.array([0.0, 1.0, 0.0])
    phase = Phase("reference push", {gripper: approach + spec.push_um * direction}, spec.speed_um_s)
    checker.check(phase, checker.current_positions())
    own = own_sensor(rig, gripper)
    target = float(spec.force_uN) if own is None else min(float(spec.force_uN), 0.5 * float(own.range_uN))
    y0 = float(approach[1])
    rec = CurveRecorder(reference, {f"{gripper}.y": m.y}, rig.clock, rate_hz=min(200.0, reference.max_rate_hz),
                        stop_when=drop_or_limit(0.0, float("inf"), lambda r: r.positions_um[f"{gripper}.y"][-1] - y0,
                                                spec.push_um * 0.999, max_uN=target))
    m.y.set_speed(spec.speed_um_s)
    move_while_sampling(m.move_to_um(tuple(phase.targets[gripper])), rec, check)
    arrays = rec.arrays()
    displacement = np.asarray(arrays[f"{gripper}.y_um"], dtype=float) - y0
    ratio = None
    if own is not None:  # the sensor check: the gripper's sensor and the reference under the same load
        pairs = [(own.read().force_uN, reference.read().force_uN) for _ in range(HOLD_SAMPLES)]
        mine, theirs = (float(np.mean(v)) for v in zip(*pairs))
        ratio = None if theirs <= 0 else round(-mine / theirs, 5)  # the jaw is pushed back: its sensor reads < 0
    try:
        slope, rms, n = fit_contact_slope(displacement, arrays["force_uN"])
    finally:
        for name, tgt, speed in (("from the reference: back", approach, spec.speed_um_s * 4),
                                 ("from the reference: up", checker.glass_safe_position(gripper, approach),
                                  motion.approach_speed_um_s),
                                 ("from the reference: over", checker.glass_safe_position(gripper, start),
                                  motion.approach_speed_um_s),
                                 ("from the reference: down", start, motion.approach_speed_um_s)):
            run_phase(rig, checker, Phase(name, {gripper: tgt}, speed), control=_Control(check))
        if jaws is not None and opening is not None:
            jaws.open_to_um(opening).wait(check=check)
    return ReferencePush(gripper, slope, rms, n, float(np.max(arrays["force_uN"])), None if own is None else own.name,
                         ratio, {"displacement_um": displacement, "force_uN": np.asarray(arrays["force_uN"]),
                                 "t_s": np.asarray(arrays["t_s"])})


def measure_rig_compliance(rig, checker, spec, grippers, motion, check, *, progress=None,
                           say=None) -> tuple[RigCompliance, list[ReferencePush]]:
    """The check (see the module): the stage at the reference's taught position and back; ``grippers`` pushed
    one after the other (a gripper whose push fails is named in ``failed``, the others go on; a stop ends it)."""
    reference = reference_of(rig, spec)
    stage = rig.xy_stage
    if spec.stage_um is not None and stage is None:
        raise BadInputError("[force_reference] stage_um is given but the rig has no XY stage (stage.x, stage.y)")
    sensors = [*reference.sensors, *[s for s in rig.force_sensors.values() if s.attached_to in grippers]]
    tares = tare_all(rig, sensors)  # (the grippers away from the reference: nothing loads them)
    home_xy = None if stage is None else stage.position_um()
    home_deg = None if rig.rotary is None else float(rig.rotary.position())
    pushes: list[ReferencePush] = []
    failed: dict[str, str] = {}
    try:
        _stage_to(rig, spec.stage_um, spec.stage_deg if rig.rotary is not None else None, check)
        for k, g in enumerate(grippers):
            if progress:
                progress(f"reference push {g}", k / max(len(grippers), 1))
            try:
                pushes.append(push_reference(rig, checker, spec, g, motion, check))
            except BadInputError as exc:  # this gripper's push refused or unreadable: the others go on
                failed[g] = str(exc)
                if say:
                    say(f"reference push of {g} not measured: {exc}")
    finally:
        try:
            _stage_to(rig, home_xy, home_deg, check)
        except FibrobotError as exc:
            if say:
                say(f"the stage did not go back after the sensor check: {exc}")
            raise
    k_ref = float(spec.stiffness_N_per_m)
    grip = tuple(GripperCompliance(p.gripper, round(max(1.0 / p.stiffness_N_per_m - 1.0 / k_ref, 0.0), 9),
                                   round(p.stiffness_N_per_m, 3), round(p.fit_rms_uN, 3), p.samples, p.sensor,
                                   p.sensor_ratio) for p in pushes)
    check_done = RigCompliance(created=dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                               reference=reference.name, reference_stiffness_N_per_m=k_ref, grippers=grip,
                               tares=tuple(tares), failed=failed)
    if progress:
        progress("sensor check done", 1.0)
    return check_done, pushes


def _stage_to(rig, xy, angle_deg, check) -> None:
    statuses = []
    if xy is not None and rig.xy_stage is not None:
        statuses += rig.xy_stage.move_to_um(tuple(xy))
    if angle_deg is not None and rig.rotary is not None:
        statuses.append(rig.rotary.move_to(angle_deg))
    for st in statuses:
        st.wait(st.timeout_s + 5.0, check=check)


class _Control:
    """run_phase's control: only its checkpoint."""

    def __init__(self, check):
        self.checkpoint = check or (lambda: None)
