"""The station's measured heights: autofocus on the sample plane (per zoom, kept in the zoom's imaging
profile) and touch-down of each jaw on the glass (kept per rig in ``heights.toml`` beside its
calibrations), and the frames rebuilt on them.

Functions of a :class:`~fibrobot_core.station.station.Station` (its ``bench``, ``frames``, ``latch``,
``control``, ``imaging``, ``events``); the station's ``autofocus()`` and ``touch_down()`` call them.
Each begins as an operator's procedure (refused while stopped), honours the stop at every move, and one
that faults or is stopped ends in the station's safe state.
"""

from __future__ import annotations

from dataclasses import replace
from datetime import UTC, datetime

from fibrobot_core.automation.autofocus import Autofocus, AutofocusParams, FocusSweep
from fibrobot_core.automation.heights import HeightsStore
from fibrobot_core.automation.imaging_profile import ImagingProfile
from fibrobot_core.automation.motion import MotionChecker
from fibrobot_core.automation.touch_down import (
    TouchDown,
    TouchDownParams,
    back_to_ready,
    refuse_touch_down,
    touch_down,
)
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.zoom import same_zoom


def heights_store(station) -> HeightsStore:
    return HeightsStore(station.store.folder)


def touch_down_all(station, names=None, params: TouchDownParams | None = None, *,
                   begin: bool = True) -> dict[str, TouchDown]:
    """Each of ``names`` (default: every calibrated manipulator) touched down in turn, the others at their
    ready positions; the results kept and the frames rebuilt on them.  Returns name -> TouchDown.
    ``begin`` False: part of the station's own preparation (the simulated rig's first use), not an
    operator's procedure (no new ``opened`` state: the opening sends it).  ``params``: default the
    station's tree's ``[touch_down]``."""
    params = params or station.vision_params.touch_down
    rig, frames = station.rig, station.frames
    names = list(names) if names else ([n for n in rig.manipulators if frames is not None and n in frames]
                                       or list(rig.manipulators))
    why = refuse_touch_down(rig, frames, names)
    if why is not None:
        station.events.refused.emit(f"touch-down: {why}")
        raise BadInputError(f"touch-down refused: {why}")
    if begin:
        station.latch.begin()
    else:
        station.latch.check()
    check = station.control.checkpoint
    checker = MotionChecker(rig, frames, station.params)
    done: dict[str, TouchDown] = {}
    try:
        station.say(f"touch-down of {', '.join(names)}: each tip lowered slowly onto the glass")
        station._to_ready()  # (every gripper out of the view first)
        for k, name in enumerate(names):
            station.events.progress.emit(f"touch-down {name}", k / len(names))
            done[name] = touch_down(rig, frames, name, station.image_shape, params=params, motion=station.params,
                                    checker=checker, check=check, say=station.say)
            back_to_ready(rig, frames, checker, name, station.image_shape, station.params, check)
    except FibrobotError as exc:
        station._ended_badly("touch-down", exc)
        if done:
            _keep(station, done, begin)
        raise
    station.events.progress.emit("touch-down done", 1.0)
    _keep(station, done, begin)
    return done


def _keep(station, done: dict[str, TouchDown], announce: bool = True) -> None:
    path = heights_store(station).save(done)
    station.say(f"glass heights kept in {path}")
    station._use(station.calibrations)  # the frames, hence the cycles' heights, on the measured glass
    if station.frames is not None:
        station.checker = MotionChecker(station.rig, station.frames, station.params)
    if announce:
        station.events.opened.emit(station.state())


def autofocus(station, zooms=None, params: AutofocusParams | None = None) -> dict[float, FocusSweep]:
    """The focus sweep at each of ``zooms`` (default: the optics' zoom now); each one's in-focus position
    kept in its imaging profile (one made from the settings now where none is saved).  The optics end at
    the zoom they started at, in focus.  Returns zoom -> FocusSweep.  ``params``: default the station's
    tree's ``[autofocus]``."""
    params = params or station.vision_params.autofocus
    optics = station.rig.optics
    if optics is None:
        raise BadInputError("autofocus: this rig has no motorized focus (no [optics] in its profile)")
    station.latch.begin()
    start_zoom = optics.zoom()
    zooms = [float(z) for z in (zooms or [start_zoom])]
    lo, hi = optics.zoom_range()
    for z in zooms:
        if not lo <= z <= hi:
            raise BadInputError(f"autofocus: zoom {z:g} is outside the optics' {lo:g} .. {hi:g}")
    rig = station.rig
    light = rig.backlight.intensity_percent
    out: dict[float, FocusSweep] = {}
    try:
        if rig.calibration_light.on:
            rig.calibration_light.set_intensity_percent(0.0)
        if not rig.backlight.on:
            rig.backlight.set_intensity_percent(100.0)
        for k, zoom in enumerate(zooms):
            station.imaging.set({"zoom": zoom})

            def progress(message, fraction, k=k):
                station.events.progress.emit(message, (k + fraction) / len(zooms))

            sweep = Autofocus(optics, station.bench.cameras, station.bench.clock, params,
                              check=_check(station), progress=progress).run()
            out[zoom] = sweep
            _store_focus(station, sweep)
            station.say(f"autofocus at zoom {sweep.zoom:.2f}: in focus at {sweep.in_focus_steps} focus steps "
                        f"({sweep.frames} frames; the sharpness curve {sweep.width_steps:.0f} steps wide at half "
                        "height)")
        if not same_zoom(optics.zoom(), start_zoom):
            station.imaging.set({"zoom": start_zoom})  # (its profile brings its focus back)
    except FibrobotError as exc:
        station.events.error.emit(f"autofocus: {exc}")
        raise
    finally:
        if rig.backlight.intensity_percent != light and light > 0:
            rig.backlight.set_intensity_percent(light)
        station.imaging.report(station.zoom)
    return out


def _check(station):
    def check() -> None:
        station.latch.check()
        station.control.checkpoint()
    return check


def _store_focus(station, sweep: FocusSweep) -> None:
    """The sweep's in-focus position in the imaging profile of its zoom (made from the settings now
    when none is saved)."""
    store = station.imaging.store
    if store is None:
        return
    now = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    profile = store.for_zoom(sweep.zoom)
    if profile is None:
        cam, rig = station.bench.cameras[0], station.rig
        profile = ImagingProfile(zoom=sweep.zoom, exposure_us=cam.exposure_us, gain_db=cam.gain_db,
                                 backlight_percent=rig.backlight.intensity_percent or 100.0,
                                 um_per_px=rig.optics.um_per_px(), notes="made by autofocus")
        if station.vision_params is not None:
            profile = replace(profile, vision=station.vision_params)
    profile = replace(profile, focus_steps=sweep.in_focus_steps, focus_measured_at=now, saved_at="")
    store.save(profile)
