"""Calibrating a manipulator on the open station (the calibration wizard's procedure, no Qt).

:func:`check_marker` prepares as the run will (the others parked, the
calibration light on), returns the plan the run will visit and where each
view finds the marker; :func:`calibrate` runs it (cancelled by the caller's
event or by the station's stop); :func:`after_calibration` puts the rig back
for the sequences; :func:`save_calibration` keeps the result in the store.
:func:`imaging_before` and :func:`restore_imaging` put the optics and
lights back as they were before a calibration that is cancelled (a run
leaves the backlight off and the calibration light on where it stops).
"""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.calibration.marker_tracker import track_marker
from fibrobot_core.calibration.run import CalibrationCancelled, CalibrationRun, CalibrationSettings
from fibrobot_core.calibration.store import CalibrationStore, calibration_document
from fibrobot_core.errors import FibrobotError
from fibrobot_core.hardware.referencing import manipulator_referenced, refuse_unreferenced
from fibrobot_core.station.stop import Stopped
from fibrobot_core.zoom import same_zoom

LIGHT_SETTINGS = ("exposure_us", "gain_db", "backlight_percent")


class _Either:
    """Set when any of the events is (the wizard's cancel, the station's stop).  ``on_poll`` is called
    at each look (the run looks while it waits for each move: a front end follows the axes there)."""

    def __init__(self, *events, on_poll=None):
        self.events, self.on_poll = events, on_poll

    def is_set(self) -> bool:
        if self.on_poll is not None:
            self.on_poll()
        return any(e.is_set() for e in self.events)


def _run(station, name: str, settings: CalibrationSettings | None, **options) -> CalibrationRun:
    bench = station.bench
    centre = options.pop("centre_um", None)
    if centre is None and bench.simulated:
        centre = bench.simulation.calibration_start(name)
    return CalibrationRun(bench, name, settings or station.calibration_settings or CalibrationSettings(),
                          centre_um=centre, **options)


def plan_of(station, run: CalibrationRun) -> dict:
    """The run's planned positions, also in N's frame (the 3D view's) when the station's calibrations
    can place this manipulator's frame."""
    frames = station.frames
    grid, validation = run.plan_um, run.validation_plan_um
    plan = {"manipulator": run.name, "centre_um": run.centre_um, "span_um": run.span_um(),
            "grid": run.settings.grid, "validation_grid": run.settings.validation,
            "grid_um": grid, "validation_um": validation, "zoom": run.zoom(), "frame": run.name}
    if frames is not None and run.name in frames and "N" in frames:
        plan["grid_um"] = frames.transfer(grid, run.name, "N")
        plan["validation_um"] = frames.transfer(validation, run.name, "N")
        plan["frame"] = "N"
    return plan


def check_marker(station, name: str, settings: CalibrationSettings | None = None) -> tuple[dict, list]:
    """(plan, found): the run's plan, and per camera the marker's (u, v) or None.  The lights are put
    back for imaging afterwards."""
    station._check_not_stopped()
    rig, bench = station.rig, station.bench
    try:
        run = _run(station, name, settings)
        run.prepare()
        plan = plan_of(station, run)
        if bench.simulated:
            for st in rig.manipulators[name].move_to_um(run.centre_um):
                st.wait(check=station.control.checkpoint)
        found = []
        for frame in bench.views():  # exposed after the move and the calibration light's switch
            r = track_marker(frame.image, bench.profile.marker, jaw_heading_deg=bench.profile.jaw_heading(name))
            found.append(None if r is None else [float(r.designated_px[0]), float(r.designated_px[1])])
    finally:
        rig.calibration_light.set_intensity_percent(0.0)
        rig.backlight.set_intensity_percent(100.0)
    return plan, found


def calibrate(station, name: str, settings: CalibrationSettings | None = None, *, centre_um=None,
              cancel=None, progress=None, observe=None, on_poll=None):
    """The calibration run of ``name`` (the grid about ``centre_um``, as previewed); ``observe(run)``
    is called with the run before it starts (the wizard reads its observations as they come);
    ``on_poll()`` each time the run checks for a cancel, while it waits for its moves (a cheap call:
    the GUI reports the positions from there, throttled)."""
    try:
        station._begin()
    except Stopped as exc:
        raise CalibrationCancelled(f"calibration of {name} cancelled before it began: stopped "
                                   f"({station.latch.reason}); press Resume, then run it again") from exc
    refuse_unreferenced(station.rig, name, f"calibration of {name} not started")
    events = (station.latch,) if cancel is None else (cancel, station.latch)
    run = _run(station, name, settings, centre_um=centre_um, cancel=_Either(*events, on_poll=on_poll),
               progress=progress)
    if observe is not None:
        observe(run)
    rig = station.rig
    lights = [(light, light.intensity_percent) for light in (rig.backlight, rig.calibration_light)]
    try:
        return run.run()
    except Stopped as exc:  # (met at the driver's edge before the run's own check: the same cancel)
        raise CalibrationCancelled(f"calibration of {name} cancelled: stopped ({station.latch.reason}) after "
                                   f"{len(run.observations)} calibration points; they are kept") from exc
    finally:  # the lights as they were, however the run ended (a stop or a cancel leaves no dark views)
        for light, percent in lights:
            try:
                light.set_intensity_percent(percent)
            except FibrobotError as exc:
                station.events.error.emit(f"after the calibration run: {light.name} not restored ({exc})")


def after_calibration(station) -> None:
    """The grippers back where the sequences expect them, the zoom's imaging again (the calibration
    light off).  Nothing moves after a stop."""
    try:
        if not station.stopped:
            for line in station.recover():
                station.say(f"after the calibration: {line}")
    finally:
        station.imaging.apply_zoom_profile()
        station.imaging.report(station.zoom)


def save_calibration(station, cal, folder: str | Path | None = None) -> Path:
    """The calibration kept in ``folder`` (default: the station's store); returns its file."""
    store = station.store if folder is None else CalibrationStore(folder)
    try:
        return store.save(calibration_document(cal, profile=station.profile,
                                               referenced=manipulator_referenced(station.rig, cal.manipulator)))
    except OSError as exc:
        raise FibrobotError(f"calibration not saved in {store.folder}: {exc.strerror or exc}") from exc


def imaging_before(station) -> dict:
    """The optics, cameras and lights as they are now (for :func:`restore_imaging`)."""
    state = station.imaging.state(station.zoom)
    state["calibration_light_percent"] = station.rig.calibration_light.intensity_percent
    return state


def restore_imaging(station, before: dict) -> list[str]:
    """Lights, exposure and gain as in ``before``, and the zoom and focus unless the station is
    stopped (they are motion: nothing moves until the operator resumes).  Returns what was said."""
    said = []
    optics = station.rig.optics
    zoom = before.get("zoom")
    if optics is not None and zoom is not None and not same_zoom(optics.zoom(), zoom):
        if station.stopped:
            said.append(f"the zoom stays at {optics.zoom():.2f} (stopped): set it back to {zoom:.2f} in Devices "
                        "after Resume")
        else:
            station.imaging.set({"zoom": zoom, **({"focus_steps": before["focus_steps"]}
                                                  if "focus_steps" in before else {})})
            said.append(f"zoom back at {zoom:.2f}")
    station.rig.calibration_light.set_intensity_percent(float(before.get("calibration_light_percent", 0.0)))
    station.imaging.apply_settings({k: before[k] for k in LIGHT_SETTINGS if k in before})  # after a zoom's profile
    units = {"exposure_us": ("exposure", "µs"), "gain_db": ("gain", "dB"), "backlight_percent": ("backlight", "%")}
    said.append("lights, exposure and gain as before: " + ", ".join(
        f"{units[k][0]} {before[k]:g} {units[k][1]}" for k in LIGHT_SETTINGS if k in before)
        + ", calibration light off" * (not before.get("calibration_light_percent")))
    for line in said:
        station.say(line)
    station.imaging.report(station.zoom)
    return said
