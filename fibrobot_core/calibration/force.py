"""A force sensor's calibration, applied in software, and its store with history.

A force sensor reports a raw force (µN, its driver's conversion of the device's units); the
calibration maps it to the force applied: ``force = scale * (raw - offset_uN)``.  ``scale`` is
the sensitivity correction found against a reference (a weight, a calibrated spring),
``offset_uN`` the raw reading at no load that a tare does not remove (0 for a sensor tared
before use).  ``stiffness_N_per_m`` is the sensor's own stiffness: under a force F it deflects
F / k, which a displacement measured by the positioners includes and a fiber's extension does
not (µN / (N/m) = µm).

The store is a folder of JSON files, one per calibration, named ``<UTC time>_<sensor>.json`` and
never overwritten: the history is the folder (as the cameras' calibrations,
:mod:`fibrobot_core.calibration.store`).
"""

from __future__ import annotations

import datetime as dt
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from fibrobot_core.errors import BadInputError, ParameterError
from fibrobot_core.files import json_text, read_json, unused_path, write_text_atomically

FORMAT = "fibrobot.force-calibration"
VERSION = 1
CORRUPT_HINT = "; move it out of the folder (an older calibration is used then) or calibrate the sensor again"
MAX_BYTES = 1024 * 1024


@dataclass(frozen=True)
class ForceCalibration:
    """raw µN -> calibrated µN: ``scale * (raw - offset_uN)``; the identity when nothing was measured."""

    sensor: str = ""  # the force sensor's name in the rig profile
    attached_to: str = ""  # the gripper or probe it sat on when calibrated
    scale: float = 1.0  # calibrated µN per raw µN
    offset_uN: float = 0.0  # the raw reading at no load (after the tare, if one was done)
    stiffness_N_per_m: float | None = None  # the sensor's own stiffness; None: not measured (taken as rigid)
    created: str = ""  # ISO 8601, UTC ("" : never calibrated)
    by: str = ""  # who calibrated it
    reference: str = ""  # what against: "2.000 g weight (19.61 mN)", "spring k = 1.02 N/m (cert. 123)"
    notes: str = ""

    def __post_init__(self):
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale > 0):
            raise ParameterError(f"force calibration of {self.sensor or 'a sensor'}: scale = {self.scale!r}: give "
                                 "a finite number above 0 (calibrated µN per raw µN; 1 = as the sensor reads)")
        if not (isinstance(self.offset_uN, (int, float)) and math.isfinite(self.offset_uN)):
            raise ParameterError(f"force calibration of {self.sensor or 'a sensor'}: offset_uN = "
                                 f"{self.offset_uN!r}: give a finite number (µN)")
        k = self.stiffness_N_per_m
        if k is not None and not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
            raise ParameterError(f"force calibration of {self.sensor or 'a sensor'}: stiffness_N_per_m = {k!r}: "
                                 "give a finite number above 0 (N/m), or leave it out (not measured)")
        if self.created:
            try:
                dt.datetime.fromisoformat(self.created)
            except ValueError:
                raise ParameterError(f"force calibration of {self.sensor or 'a sensor'}: created = "
                                     f"{self.created!r} is not an ISO 8601 date") from None

    @property
    def calibrated(self) -> bool:
        """Measured on the rig (False: the identity, the sensor's own reading)."""
        return bool(self.created)

    def apply(self, raw_uN: float) -> float:
        return self.scale * (raw_uN - self.offset_uN)

    def raw_of(self, force_uN: float) -> float:
        """The raw reading that gives ``force_uN`` (the inverse of :meth:`apply`)."""
        return force_uN / self.scale + self.offset_uN

    def deflection_um(self, force_uN: float) -> float:
        """How far the sensor itself gives under ``force_uN`` (0 when its stiffness is not known)."""
        return 0.0 if self.stiffness_N_per_m is None else force_uN / self.stiffness_N_per_m

    def displacement_without_sensor_um(self, displacement_um: float, force_uN: float) -> float:
        """A displacement measured by the positioners, less the sensor's own deflection under the force."""
        return displacement_um - self.deflection_um(force_uN)


NOMINAL = ForceCalibration()


def new_calibration(sensor: str, *, attached_to: str = "", scale: float = 1.0, offset_uN: float = 0.0,
                    stiffness_N_per_m: float | None = None, by: str = "", reference: str = "", notes: str = "",
                    created: dt.datetime | None = None) -> ForceCalibration:
    """A calibration made now (``created``: another time, UTC)."""
    created = (created or dt.datetime.now(dt.UTC)).astimezone(dt.UTC)
    return ForceCalibration(sensor=sensor, attached_to=attached_to, scale=float(scale), offset_uN=float(offset_uN),
                            stiffness_N_per_m=None if stiffness_N_per_m is None else float(stiffness_N_per_m),
                            created=created.isoformat(timespec="seconds"), by=by, reference=reference, notes=notes)


def calibration_document(cal: ForceCalibration) -> dict:
    return {"format": FORMAT, "version": VERSION, **asdict(cal)}


def calibration_from_document(data: object, where: object = "force calibration") -> ForceCalibration:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BadInputError(f"{where} is not a Fibrobot force calibration (no \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise BadInputError(f"{where} has force calibration format version {data.get('version')!r}; this Fibrobot "
                            f"reads version {VERSION}")
    fields = {k: v for k, v in data.items() if k not in ("format", "version")}
    for key in ("sensor", "created"):
        if not isinstance(fields.get(key), str) or not fields[key]:
            raise BadInputError(f"{where} is damaged: {key!r} missing{CORRUPT_HINT}")
    try:
        return ForceCalibration(**fields)
    except TypeError as exc:
        raise BadInputError(f"{where} is damaged: {exc}{CORRUPT_HINT}") from exc
    except ParameterError as exc:
        raise BadInputError(f"{where} is damaged: {exc}{CORRUPT_HINT}") from exc


def _file_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-").lower()[:32] or "sensor"


@dataclass(frozen=True)
class StoredForceCalibration:
    path: Path
    calibration: ForceCalibration

    @property
    def created(self) -> dt.datetime:
        return dt.datetime.fromisoformat(self.calibration.created)


class ForceCalibrationStore:
    """A folder of force calibrations (one rig's history; a folder that does not exist is empty)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.problems: list[str] = []  # the unreadable files the last history() met

    def save(self, cal: ForceCalibration) -> Path:
        if not cal.calibrated:
            raise BadInputError(f"force calibration of {cal.sensor!r} not saved: it has no date (make it with "
                                "new_calibration)")
        if not cal.sensor:
            raise BadInputError("force calibration not saved: it names no sensor")
        created = dt.datetime.fromisoformat(cal.created).astimezone(dt.UTC)
        stem = f"{created.strftime('%Y%m%dT%H%M%SZ')}_{_file_part(cal.sensor)}"
        path = unused_path(self.folder, stem)  # (never overwrites history)
        try:
            return write_text_atomically(path, json_text(calibration_document(cal), indent=1))
        except OSError as exc:
            raise BadInputError(f"cannot write the force calibration to {path}: {exc.strerror or exc}") from exc

    def history(self, sensor: str | None = None) -> list[StoredForceCalibration]:
        """Every readable calibration (of ``sensor``), oldest first; ``problems`` lists the others."""
        out = []
        self.problems = []
        for path in sorted(self.folder.glob("*.json")) if self.folder.is_dir() else []:
            try:
                cal = load_force_calibration(path)
            except BadInputError as exc:
                self.problems.append(str(exc))
                continue
            if sensor is None or cal.sensor == sensor:
                out.append(StoredForceCalibration(path, cal))
        return sorted(out, key=lambda c: c.created)

    def latest(self, sensor: str) -> StoredForceCalibration | None:
        """The newest calibration of ``sensor``; a damaged file in the folder is refused, naming it (it
        may have been the newest: never passed over for an older one)."""
        found = self.history(sensor)
        if self.problems:
            raise BadInputError(f"{self.problems[0]}" + (f" ({len(self.problems) - 1} more damaged)"
                                                         if len(self.problems) > 1 else ""))
        return found[-1] if found else None


def load_force_calibration(path: str | Path) -> ForceCalibration:
    path = Path(path)
    data = read_json(path, "force calibration", max_bytes=MAX_BYTES, corrupt_hint=CORRUPT_HINT)
    return calibration_from_document(data, path)
