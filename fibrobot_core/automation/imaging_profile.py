"""Imaging profiles: per zoom level, the exposure, gain, backlight and vision
parameters tuned for it.

The thesis found that the thresholds, debris size and spur length depend on
zoom and exposure and must be tuned per zoom level (SPEC 3).  The imaging
setup wizard saves one profile per zoom; the application applies it whenever
the optics reach that zoom.  Files are TOML, one per zoom, named
``zoom-<z>x.toml`` in the rig's ``imaging/`` folder (beside its calibration
store), written atomically so a crash never leaves half a profile.  A profile
may hold a flat field (each camera's dark and backlight frames, captured in
the wizard: :mod:`.flat_field_store`), kept beside it as
``zoom-<z>x.flatfield.npz``.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path

import tomli_w

from fibrobot_core.analysis.params import PER_ZOOM, VisionParams
from fibrobot_core.automation.flat_field_store import (
    FlatFieldRecord,
    flat_field_file_name,
    load_flat_fields,
    save_flat_fields,
)
from fibrobot_core.errors import ParameterError
from fibrobot_core.files import write_text_atomically
from fibrobot_core.hardware.cameras import EXPOSURE_RANGE_US, GAIN_RANGE_DB
from fibrobot_core.params import params_from_mapping, params_to_mapping
from fibrobot_core.zoom import same_zoom


@dataclass(frozen=True)
class ImagingProfile:
    zoom: float
    exposure_us: float
    gain_db: float
    backlight_percent: float
    um_per_px: float  # the pixel footprint on the sample as checked in the wizard
    vision: VisionParams = field(default_factory=VisionParams)
    saved_at: str = ""  # UTC, ISO 8601
    notes: str = ""
    flat_field: FlatFieldRecord | None = None  # the dark and backlight frames captured for it, if any
    focus_steps: int | None = None  # the sample plane in focus, found by autofocus (None: not measured)
    focus_measured_at: str = ""  # UTC, ISO 8601

    def check(self) -> None:
        """Raise ParameterError naming the first field out of its range."""
        def need(ok: bool, message: str) -> None:
            if not ok:
                raise ParameterError(f"imaging profile: {message}")
        need(isinstance(self.zoom, (int, float)) and math.isfinite(self.zoom) and self.zoom > 0,
             f"zoom must be a positive number, got {self.zoom!r}")
        lo, hi = EXPOSURE_RANGE_US
        need(isinstance(self.exposure_us, (int, float)) and lo <= self.exposure_us <= hi,
             f"exposure_us must be {lo:g} .. {hi:g} µs, got {self.exposure_us!r}")
        lo, hi = GAIN_RANGE_DB
        need(isinstance(self.gain_db, (int, float)) and lo <= self.gain_db <= hi,
             f"gain_db must be {lo:g} .. {hi:g} dB, got {self.gain_db!r}")
        need(isinstance(self.backlight_percent, (int, float)) and 0 <= self.backlight_percent <= 100,
             f"backlight_percent must be 0 .. 100 %, got {self.backlight_percent!r}")
        need(isinstance(self.um_per_px, (int, float)) and math.isfinite(self.um_per_px) and self.um_per_px > 0,
             f"um_per_px must be a positive number, got {self.um_per_px!r}")
        need(isinstance(self.vision, VisionParams), "vision must be a VisionParams")
        need(self.focus_steps is None or (isinstance(self.focus_steps, int) and self.focus_steps >= 0),
             f"focus_steps must be a whole number of steps >= 0, got {self.focus_steps!r}")

    def to_document(self) -> dict:
        doc = {"zoom": float(self.zoom), "exposure_us": float(self.exposure_us), "gain_db": float(self.gain_db),
               "backlight_percent": float(self.backlight_percent), "um_per_px": float(self.um_per_px),
               "saved_at": self.saved_at, "notes": self.notes,
               "vision": {k: v for k, v in params_to_mapping(self.vision).items() if k in PER_ZOOM}}
        if self.flat_field is not None:
            doc["flat_field"] = self.flat_field.to_document()
        if self.focus_steps is not None:
            doc["focus_steps"] = int(self.focus_steps)
            doc["focus_measured_at"] = self.focus_measured_at
        return doc

    @classmethod
    def from_document(cls, doc: dict, where: str = "imaging profile") -> ImagingProfile:
        if not isinstance(doc, dict):
            raise ParameterError(f"{where}: not a table")
        known = {"zoom", "exposure_us", "gain_db", "backlight_percent", "um_per_px", "saved_at", "notes", "vision",
                 "flat_field", "focus_steps", "focus_measured_at"}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise ParameterError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}")
        missing = [k for k in ("zoom", "exposure_us", "gain_db", "backlight_percent", "um_per_px") if k not in doc]
        if missing:
            raise ParameterError(f"{where}: missing {', '.join(missing)}")
        try:
            vision = params_from_mapping(VisionParams, doc.get("vision", {}), "vision")
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from exc
        flat = None if "flat_field" not in doc else FlatFieldRecord.from_document(doc["flat_field"], where)
        profile = cls(zoom=doc["zoom"], exposure_us=doc["exposure_us"], gain_db=doc["gain_db"],
                      backlight_percent=doc["backlight_percent"], um_per_px=doc["um_per_px"], vision=vision,
                      saved_at=str(doc.get("saved_at", "")), notes=str(doc.get("notes", "")), flat_field=flat,
                      focus_steps=doc.get("focus_steps"), focus_measured_at=str(doc.get("focus_measured_at", "")))
        try:
            profile.check()
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from exc
        return profile


def zoom_file_name(zoom: float) -> str:
    return "zoom-" + f"{zoom:.2f}".rstrip("0").rstrip(".") + "x.toml"


class ImagingProfileStore:
    """A folder of imaging profiles, one per zoom level."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def save(self, profile: ImagingProfile, flat_fields: list | None = None, *, cameras: tuple[str, ...] = (),
             captured_at: str = "") -> Path:
        """Write ``profile``; with ``flat_fields`` (one FlatField per camera, named ``cameras``, captured
        at the profile's exposure and gain at ``captured_at``, default now) its flat field beside it."""
        profile.check()
        if not profile.saved_at:
            profile = replace(profile, saved_at=datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"))
        if flat_fields is not None:
            if len(cameras) != len(flat_fields):
                raise ParameterError(f"the flat field has {len(flat_fields)} cameras' frames, {len(cameras)} names")
            name = flat_field_file_name(zoom_file_name(profile.zoom))
            self.folder.mkdir(parents=True, exist_ok=True)
            save_flat_fields(self.folder / name, flat_fields)
            profile = replace(profile, flat_field=FlatFieldRecord(
                file=name, captured_at=captured_at or profile.saved_at, exposure_us=profile.exposure_us,
                gain_db=profile.gain_db, cameras=tuple(cameras)))
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            path = write_text_atomically(self.folder / zoom_file_name(profile.zoom),
                                         tomli_w.dumps(profile.to_document()))
        except OSError as exc:
            raise ParameterError(f"cannot save the imaging profile in {self.folder}: {exc.strerror or exc}") from exc
        return path

    def load(self, path: str | Path) -> ImagingProfile:
        path = Path(path)
        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8-sig"))
        except OSError as exc:
            raise ParameterError(f"cannot read imaging profile {path}: {exc.strerror or exc}") from exc
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ParameterError(f"imaging profile {path} is not valid TOML: {exc}; fix or delete it "
                                 "and save it again from the imaging setup wizard") from exc
        return ImagingProfile.from_document(doc, where=str(path))

    def profiles(self) -> list[ImagingProfile]:
        """Every readable profile, by zoom (a broken file raises, naming it)."""
        if not self.folder.is_dir():
            return []
        files = sorted(p for p in self.folder.glob("zoom-*x.toml") if re.match(r"zoom-[0-9.]+x\.toml$", p.name))
        return sorted((self.load(p) for p in files), key=lambda p: p.zoom)

    def flat_fields(self, profile: ImagingProfile) -> list:
        """The FlatFields of ``profile`` (one per camera), [] when it has none."""
        if profile.flat_field is None:
            return []
        return load_flat_fields(self.folder / profile.flat_field.file, len(profile.flat_field.cameras))

    def for_zoom(self, zoom: float) -> ImagingProfile | None:
        """The profile saved for this zoom level, or None."""
        path = self.folder / zoom_file_name(zoom)
        if path.is_file():
            return self.load(path)
        for profile in self.profiles():  # a file named with other rounding
            if same_zoom(profile.zoom, zoom):
                return profile
        return None
