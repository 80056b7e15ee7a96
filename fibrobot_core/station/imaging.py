"""The station's optics and light: zoom, focus, exposure, gain, backlight, and each zoom's imaging profile
with its flat field (the dark and backlight frames the analysis corrects the frames by)."""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.automation.flat_field_store import FlatFieldRecord
from fibrobot_core.automation.imaging_profile import ImagingProfileStore
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.station import flat_field_capture as capture


@dataclass
class FlatFieldInUse:
    """A flat field the station has: captured now in the imaging setup (``record.file`` "") or the
    zoom's imaging profile's; ``frames`` one FlatField per camera."""

    record: FlatFieldRecord
    frames: list

SETTINGS = ("zoom", "focus_steps", "exposure_us", "gain_db", "backlight_percent")


class StationImaging:
    """Sets the optics, cameras and backlight of ``bench``; reaching a zoom applies the imaging profile
    saved for it (its exposure, gain, backlight and vision parameters: ``on_vision`` gets those)."""

    def __init__(self, bench, store: ImagingProfileStore | None, events, say, on_vision=None):
        self.bench, self.store, self.events, self.say = bench, store, events, say
        self.on_vision = on_vision or (lambda params: None)
        self.zoom_locked = ""  # a reason the zoom may not change now (the imaging setup is open), or ""
        self.captured: FlatFieldInUse | None = None  # captured in the imaging setup, not saved yet
        self._stored: tuple[object, FlatFieldInUse | None] | None = None  # (the profile's record, loaded)
        self._said_stale = ""

    @property
    def optics(self):
        return self.bench.rig.optics

    def set(self, changes: dict) -> None:
        """Any of zoom (X), focus_steps, exposure_us and gain_db (every camera), backlight_percent."""
        unknown = sorted(set(changes) - set(SETTINGS))
        if unknown:
            raise BadInputError(f"unknown imaging setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
        optics = self.optics
        if "zoom" in changes:
            if self.zoom_locked:
                raise BadInputError(self.zoom_locked)
            if optics is None:
                raise BadInputError("this rig has no motorized zoom (no [optics] in its profile)")
            optics.set_zoom(float(changes["zoom"]))
            optics.wait_idle(self.bench.clock)
            self.apply_zoom_profile()
        if "focus_steps" in changes:
            if optics is None:
                raise BadInputError("this rig has no motorized focus (no [optics] in its profile)")
            optics.move_focus(int(changes["focus_steps"]))
            optics.wait_idle(self.bench.clock)
        self.apply_settings(changes)

    def apply_settings(self, settings: dict) -> None:
        cameras = self.bench.cameras
        if "exposure_us" in settings:
            for cam in cameras:
                cam.set_exposure_us(float(settings["exposure_us"]))
        if "gain_db" in settings:
            for cam in cameras:
                cam.set_gain_db(float(settings["gain_db"]))
        if "backlight_percent" in settings:
            self.bench.rig.backlight.set_intensity_percent(float(settings["backlight_percent"]))

    def apply_zoom_profile(self) -> None:
        """The imaging profile of the optics' zoom, if one is saved: applied, and said."""
        optics = self.optics
        if optics is None or self.store is None:
            return
        zoom = optics.zoom()
        try:
            profile = self.store.for_zoom(zoom)
        except FibrobotError as exc:  # a broken file: said, and the settings kept
            self.events.error.emit(f"imaging profile: {exc}")
            return
        if profile is None:
            self.say(f"zoom {zoom:.2f}: no imaging profile saved (Rig > Imaging setup); settings kept")
            return
        try:
            self.apply_settings({"exposure_us": profile.exposure_us, "gain_db": profile.gain_db,
                                 "backlight_percent": profile.backlight_percent})
        except FibrobotError as exc:
            self.events.error.emit(f"imaging profile of zoom {zoom:.2f} not applied: {exc}")
            return
        applied = self.on_vision(profile.vision)  # the station's whole tree with the profile's per-zoom tables
        self.events.vision_applied.emit(profile.vision if applied is None else applied)
        self._apply_focus(zoom, profile)
        self.say(f"zoom {zoom:.2f}: imaging profile of {profile.saved_at or 'unknown date'} applied "
                 f"(exposure {profile.exposure_us:g} µs, gain {profile.gain_db:g} dB, backlight "
                 f"{profile.backlight_percent:g} %)")

    def _apply_focus(self, zoom: float, profile) -> None:
        """The sample plane in focus as the zoom's autofocus found it, or said that it was not measured."""
        if profile.focus_steps is None:
            self.say(f"zoom {zoom:.2f}: focus not measured (fibrobot autofocus, Rig > Autofocus); focus kept "
                     f"at {self.optics.focus_steps()} steps")
            return
        try:
            self.optics.move_focus(profile.focus_steps)
            self.optics.wait_idle(self.bench.clock)
        except FibrobotError as exc:
            self.events.error.emit(f"zoom {zoom:.2f}: focus not set to the autofocus's {profile.focus_steps} "
                                   f"steps: {exc}")
            return
        self.say(f"zoom {zoom:.2f}: focus at {profile.focus_steps} steps (autofocus of "
                 f"{profile.focus_measured_at or 'unknown date'})")

    # -- the flat field --------------------------------------------------------------
    def capture_flat_field(self, *, sample_removed: bool = False,
                           frames: int = capture.FRAMES_PER_CAPTURE) -> FlatFieldInUse:
        """Each camera's dark frame (lights off) and backlight frame (no sample), held as the imaging
        setup's until it saves the profile (:meth:`save_profile`) or cancels (:meth:`drop_capture`)."""
        darks = capture.capture_dark(self.bench, frames)
        self.say("dark frames captured (backlight off)")
        backlights = capture.capture_backlight(self.bench, frames, sample_removed=sample_removed)
        cam = self.bench.cameras[0]
        self.captured = FlatFieldInUse(
            FlatFieldRecord(file="", captured_at=capture.now_utc(), exposure_us=cam.exposure_us, gain_db=cam.gain_db,
                            cameras=tuple(c.name for c in self.bench.cameras)),
            capture.flat_fields_of(darks, backlights))
        self.say("backlight frames captured (no sample in view)" +
                 ("; the simulator put the sample back" if self.bench.simulation is not None else
                  ": put the sample back"))
        return self.captured

    def drop_capture(self) -> None:
        self.captured = None

    def save_profile(self, profile):
        """The imaging setup's profile saved, with the flat field captured in it (if any)."""
        if self.store is None:
            raise BadInputError("this station has no imaging profile folder")
        c = self.captured
        if c is None:
            path = self.store.save(profile)
        else:
            path = self.store.save(profile, c.frames, cameras=c.record.cameras, captured_at=c.record.captured_at)
        self.captured, self._stored = None, None
        return path

    def flat_field_state(self) -> dict | None:
        """The flat field the analysis would use, as shown: captured_at, source ("capture" or
        "profile"), stale (why, or None); None when there is none."""
        use, source = (self.captured, "capture") if self.captured is not None else (self._profile_flat(), "profile")
        if use is None:
            return None
        cam = self.bench.cameras[0]
        return {"captured_at": use.record.captured_at, "source": source,
                "stale": use.record.stale(exposure_us=cam.exposure_us, gain_db=cam.gain_db)}

    def flat_fields(self) -> list | None:
        """One FlatField per camera for the analysis of the frames now (the imaging setup's capture,
        else the zoom's profile's), or None when there is none or it is stale (said once)."""
        use = self.captured if self.captured is not None else self._profile_flat()
        if use is None:
            return None
        cam = self.bench.cameras[0]
        why = use.record.stale(exposure_us=cam.exposure_us, gain_db=cam.gain_db)
        if why is not None:
            if why != self._said_stale:
                self.say(f"flat field not used: {why} (Rig > Imaging setup)")
                self._said_stale = why
            return None
        if len(use.frames) != len(self.bench.cameras):
            return None
        return use.frames

    def _profile_flat(self) -> FlatFieldInUse | None:
        optics = self.optics
        if optics is None or self.store is None:
            return None
        try:
            profile = self.store.for_zoom(optics.zoom())
            record = None if profile is None else profile.flat_field
            if self._stored is not None and self._stored[0] == record:
                return self._stored[1]
            use = None if record is None else FlatFieldInUse(record, self.store.flat_fields(profile))
        except FibrobotError as exc:
            self.events.error.emit(f"imaging profile's flat field: {exc}")
            use, record = None, None
        self._stored = (record, use)
        return use

    def state(self, calibrated_zoom: float) -> dict:
        """The settings as read back from the devices."""
        rig, cam = self.bench.rig, self.bench.cameras[0]
        state = {"exposure_us": cam.exposure_us, "gain_db": cam.gain_db,
                 "backlight_percent": rig.backlight.intensity_percent, "calibrated_zoom": calibrated_zoom,
                 "flat_field": self.flat_field_state()}
        try:
            if rig.optics is not None:
                state.update(zoom=rig.optics.zoom(), um_per_px=rig.optics.um_per_px(),
                             focus_steps=rig.optics.focus_steps(), zoom_range=rig.optics.zoom_range())
        except FibrobotError as exc:  # the rest is still shown
            self.events.error.emit(f"optics: {exc}")
        return state

    def report(self, calibrated_zoom: float) -> None:
        """The settings as an ``imaging`` event."""
        self.events.imaging.emit(self.state(calibrated_zoom))
