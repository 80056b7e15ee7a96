"""The flat field of a zoom's imaging profile: each camera's dark frame
(backlight off) and backlight frame (backlight on, no sample), captured in
the imaging setup wizard and kept beside the profile's TOML as
``zoom-<z>x.flatfield.npz`` (written atomically).

A flat field holds for the exposure and gain it was captured at (the dark
frame's hot pixels grow with the exposure, the backlight frame's light with
both) and while the light and optics stay as they were: it is **stale** after
a change of exposure or gain, or after :data:`STALE_AFTER_DAYS` days (lamps
age, dust moves), and a stale one is not used (the analysis falls back to the
frame's own background estimate, with a warning) until it is captured again.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from fibrobot_core.errors import ParameterError
from fibrobot_core.files import write_bytes_atomically
from fibrobot_core.vision.illumination import FlatField

STALE_AFTER_DAYS = 7  # the issue's: a week (a backlight's LEDs drift, dust settles or moves)
EXPOSURE_TOLERANCE = 0.005  # relative: the exposure read back may differ by rounding
GAIN_TOLERANCE_DB = 0.05
TIME_FORMAT = "%Y-%m-%dT%H:%M:%SZ"


@dataclass(frozen=True)
class FlatFieldRecord:
    """What an imaging profile says of its flat field (its ``[flat_field]`` table)."""

    file: str  # the .npz beside the profile
    captured_at: str  # UTC, ISO 8601
    exposure_us: float
    gain_db: float
    cameras: tuple[str, ...]  # the cameras' names, in the profile's order (one dark + backlight each)

    def to_document(self) -> dict:
        return {"file": self.file, "captured_at": self.captured_at, "exposure_us": float(self.exposure_us),
                "gain_db": float(self.gain_db), "cameras": list(self.cameras)}

    @classmethod
    def from_document(cls, doc: object, where: str) -> FlatFieldRecord:
        keys = ("file", "captured_at", "exposure_us", "gain_db", "cameras")
        if not isinstance(doc, dict) or sorted(doc) != sorted(keys):
            raise ParameterError(f"{where}: [flat_field] needs exactly {', '.join(keys)}")
        try:
            captured = datetime.strptime(str(doc["captured_at"]), TIME_FORMAT)
            numbers_ok = all(isinstance(doc[k], (int, float)) and math.isfinite(doc[k])
                             for k in ("exposure_us", "gain_db"))
        except ValueError:
            captured, numbers_ok = None, False
        if captured is None or not numbers_ok or not isinstance(doc["cameras"], list) or not doc["cameras"]:
            raise ParameterError(f"{where}: [flat_field] is malformed (captured_at as {TIME_FORMAT}, exposure_us and "
                                 "gain_db numbers, cameras a list of names): capture it again in the imaging wizard")
        return cls(file=str(doc["file"]), captured_at=str(doc["captured_at"]), exposure_us=float(doc["exposure_us"]),
                   gain_db=float(doc["gain_db"]), cameras=tuple(str(c) for c in doc["cameras"]))

    def stale(self, *, exposure_us: float, gain_db: float, now: datetime | None = None) -> str | None:
        """Why this flat field no longer holds at these settings (a sentence), or None."""
        now = now or datetime.now(UTC)
        captured = datetime.strptime(self.captured_at, TIME_FORMAT).replace(tzinfo=UTC)
        if abs(exposure_us - self.exposure_us) > EXPOSURE_TOLERANCE * self.exposure_us:
            return (f"captured at exposure {self.exposure_us:g} µs, the cameras are at {exposure_us:g} µs: "
                    "capture the dark and backlight frames again")
        if abs(gain_db - self.gain_db) > GAIN_TOLERANCE_DB:
            return (f"captured at gain {self.gain_db:g} dB, the cameras are at {gain_db:g} dB: capture the dark "
                    "and backlight frames again")
        age = now - captured
        if age > timedelta(days=STALE_AFTER_DAYS):
            return (f"captured {age.days} days ago ({self.captured_at}), more than {STALE_AFTER_DAYS}: capture the "
                    "dark and backlight frames again")
        return None


def flat_field_file_name(profile_file_name: str) -> str:
    """``zoom-2x.toml`` -> ``zoom-2x.flatfield.npz``."""
    return profile_file_name.removesuffix(".toml") + ".flatfield.npz"


def save_flat_fields(path: Path, flat_fields: list[FlatField]) -> Path:
    """Each camera's dark and backlight frames into ``path`` (.npz, atomically)."""
    arrays = {}
    for k, ff in enumerate(flat_fields):
        arrays[f"dark_{k}"], arrays[f"backlight_{k}"] = ff.dark, ff.backlight
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    try:
        return write_bytes_atomically(path, buffer.getvalue())
    except OSError as exc:
        raise ParameterError(f"cannot save the flat field in {path}: {exc.strerror or exc}") from exc


def load_flat_fields(path: Path, cameras: int) -> list[FlatField]:
    """The ``cameras`` flat fields kept in ``path``."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return [FlatField(dark=data[f"dark_{k}"], backlight=data[f"backlight_{k}"]) for k in range(cameras)]
    except (OSError, KeyError, ValueError) as exc:
        raise ParameterError(f"cannot read the flat field {path} ({exc}): capture it again in the imaging "
                             "setup wizard") from exc
