"""The station's sensor check before a session (:mod:`fibrobot_core.automation.rig_compliance`): run with the
station's motion checks and control, kept with its history beside the rig's calibrations, written into the
open run folder, and used by the force tests from then on (their load path's compliance subtracted)."""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.automation.motion import MotionChecker
from fibrobot_core.automation.rig_compliance import measure_rig_compliance
from fibrobot_core.calibration.rig_compliance import RigCompliance, RigComplianceStore
from fibrobot_core.errors import BadInputError, FibrobotError


def compliance_store(station) -> RigComplianceStore:
    return RigComplianceStore(Path(station.store.folder) / "compliance")


def refuse_sensor_check(station) -> str | None:
    if station.profile.force_reference is None:
        return ("this rig has no reference force sensor ([force_reference] in its profile): its force sensors "
                "can be tared, but neither checked against a reference load nor the rig's compliance measured")
    if station.frames is None:
        return f"calibrate the rig first (missing: {', '.join(station.missing) or 'calibrations'})"
    return None


def check_sensors(station, grippers=None) -> RigCompliance:
    """Tare the force sensors, push each calibrated gripper (or ``grippers``) against the reference; the check
    is saved, written into the run folder, and the force tests use it from then on."""
    why = refuse_sensor_check(station)
    if why is not None:
        station.events.refused.emit(f"sensor check: {why}")
        raise BadInputError(f"sensor check refused: {why}")
    spec, rig, frames = station.profile.force_reference, station.rig, station.frames
    names = list(grippers) if grippers else [g for g in spec.approach_um if g in frames and g in rig.manipulators]
    station.latch.begin()
    checker = MotionChecker(rig, frames, station.params)
    try:
        station.say(f"sensor check: the force sensors tared, then {', '.join(names)} pushed against the reference")
        station._to_ready()
        result, _pushes = measure_rig_compliance(rig, checker, spec, names, station.params,
                                                 station.control.checkpoint, progress=station.events.progress.emit,
                                                 say=station.say)
        station._to_ready()
    except FibrobotError as exc:
        station._ended_badly("sensor check", exc)
        raise
    path = compliance_store(station).save(result)
    station.rig_compliance = result
    if station.run is not None:
        station.run.record_sensor_check(result.to_document())
    for g in result.grippers:
        flag = "" if g.sensor_ok is not False else "  <- its sensor reads off the reference: calibrate it"
        station.say(f"  {g.gripper}: load path {g.compliance_um_per_uN * 1e3:.4f} nm/µN "
                    f"(k {g.path_stiffness_N_per_m:.1f} N/m with the reference)"
                    + ("" if g.sensor_ratio is None else f", {g.sensor} reads {g.sensor_ratio:.4f} of the reference")
                    + flag)
    station.say(f"sensor check kept in {path}")
    return result


def latest_compliance(station) -> RigCompliance | None:
    """The newest check of this rig (None: never checked); a damaged file is said, not passed over silently."""
    try:
        return compliance_store(station).latest()
    except BadInputError as exc:
        station.say(f"the rig's compliance is not used: {exc}")
        return None


def simulated_compliance_truth(station) -> dict[str, float] | None:
    """On the simulated rig: each gripper's true load-path compliance (µm per µN), to score a check against
    (never read by the check)."""
    sim = getattr(station.bench, "simulation", None)
    if sim is None:
        return None
    return {g: sim.handling.mechanics.rig_compliance_um_per_uN(g) for g in station.rig.manipulators}
