"""Calibrating a manipulator on the open station (the calibration wizard's procedure, no Qt).

:func:`check_marker` prepares as the run will (the others parked, the
calibration light on), returns the plan the run will visit and where each
view finds the marker; :func:`calibrate` runs it (cancelled by the caller's
event or by the station's stop); :func:`after_calibration` puts the rig back
for the sequences; :func:`save_calibration` keeps the result in the store.
"""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.calibration.marker_tracker import track_marker
from fibrobot_core.calibration.run import CalibrationRun, CalibrationSettings
from fibrobot_core.calibration.store import CalibrationStore, calibration_document
from fibrobot_core.errors import FibrobotError


class _Either:
    """Set when any of the events is (the wizard's cancel, the station's stop)."""

    def __init__(self, *events):
        self.events = events

    def is_set(self) -> bool:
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
        for cam in bench.cameras:
            r = track_marker(cam.grab().image, bench.profile.marker)
            found.append(None if r is None else [float(r.designated_px[0]), float(r.designated_px[1])])
    finally:
        rig.calibration_light.set_intensity_percent(0.0)
        rig.backlight.set_intensity_percent(100.0)
    return plan, found


def calibrate(station, name: str, settings: CalibrationSettings | None = None, *, centre_um=None,
              cancel=None, progress=None, observe=None):
    """The calibration run of ``name`` (the grid about ``centre_um``, as previewed); ``observe(run)``
    is called with the run before it starts (the wizard reads its observations as they come)."""
    station._begin()
    events = (station.latch,) if cancel is None else (cancel, station.latch)
    run = _run(station, name, settings, centre_um=centre_um, cancel=_Either(*events), progress=progress)
    if observe is not None:
        observe(run)
    rig = station.rig
    lights = [(light, light.intensity_percent) for light in (rig.backlight, rig.calibration_light)]
    try:
        return run.run()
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
        return store.save(calibration_document(cal, profile=station.profile))
    except OSError as exc:
        raise FibrobotError(f"calibration not saved in {store.folder}: {exc.strerror or exc}") from exc
