"""The station's optics and light: zoom, focus, exposure, gain, backlight, and each zoom's imaging profile."""

from __future__ import annotations

from fibrobot_core.automation.imaging_profile import ImagingProfileStore
from fibrobot_core.errors import BadInputError, FibrobotError

SETTINGS = ("zoom", "focus_steps", "exposure_us", "gain_db", "backlight_percent")


class StationImaging:
    """Sets the optics, cameras and backlight of ``bench``; reaching a zoom applies the imaging profile
    saved for it (its exposure, gain, backlight and vision parameters: ``on_vision`` gets those)."""

    def __init__(self, bench, store: ImagingProfileStore | None, events, say, on_vision=None):
        self.bench, self.store, self.events, self.say = bench, store, events, say
        self.on_vision = on_vision or (lambda params: None)
        self.zoom_locked = ""  # a reason the zoom may not change now (the imaging setup is open), or ""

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
        self.on_vision(profile.vision)
        self.events.vision_applied.emit(profile.vision)
        self.say(f"zoom {zoom:.2f}: imaging profile of {profile.saved_at or 'unknown date'} applied "
                 f"(exposure {profile.exposure_us:g} µs, gain {profile.gain_db:g} dB, backlight "
                 f"{profile.backlight_percent:g} %)")

    def state(self, calibrated_zoom: float) -> dict:
        """The settings as read back from the devices."""
        rig, cam = self.bench.rig, self.bench.cameras[0]
        state = {"exposure_us": cam.exposure_us, "gain_db": cam.gain_db,
                 "backlight_percent": rig.backlight.intensity_percent, "calibrated_zoom": calibrated_zoom}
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
