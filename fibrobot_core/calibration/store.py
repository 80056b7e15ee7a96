"""The calibration store: one human-readable, versioned JSON file per
calibration, a history of them per rig, and the checks that refuse or flag
a calibration made at another zoom, for another rig profile, or too long
ago (SPEC 5; ACQ4 issue 327, holypipette issue 97).

Files are named ``<UTC time>_<manipulator>_<zoom>x.json`` in the store's
folder and never overwritten: the history is the folder.  A file carries
the matrices with everything needed to judge them: manipulator, zoom, pixel
size, focus, the rig profile, the date, the points (sensor positions and
image points), the rejected points, reprojection and position errors and
the residual of every point.
"""

from __future__ import annotations

import datetime as dt
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fibrobot_core.calibration.camera_sides import side_problems
from fibrobot_core.calibration.distortion import RadialModel
from fibrobot_core.calibration.identity import (
    CameraIdentity,
    RigIdentity,
    identity_problems,
    manipulator_problem,
    stored_identities,
)
from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, read_json, safe_file_part, unused_path, write_text_atomically
from fibrobot_core.zoom import same_zoom

_log = logging.getLogger(__name__)
FORMAT = "fibrobot.calibration"
CORRUPT_HINT = "; use an older calibration from the history or calibrate again"
VERSION = 1

#: a calibration file is tens of kilobytes (a few hundred points); one larger than this is refused unread
MAX_CALIBRATION_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class StoredCalibration:
    """A calibration as read back: the document, with the matrices as arrays."""

    path: Path | None
    document: dict

    @property
    def manipulator(self) -> str:
        return self.document["manipulator"]

    @property
    def zoom(self) -> float | None:
        return self.document.get("zoom")

    @property
    def created(self) -> dt.datetime:
        return dt.datetime.fromisoformat(self.document["created"])

    @property
    def matrices(self) -> list[np.ndarray]:
        return [np.asarray(c["P"], dtype=np.float64) for c in self.document["cameras"]]

    @property
    def camera_names(self) -> list[str]:
        return [c["name"] for c in self.document["cameras"]]

    @property
    def identities(self) -> list[CameraIdentity | None]:
        """The cameras it was made with, in its order (None: an older file's, without a serial number)."""
        return stored_identities(self.document)

    @property
    def distortions(self) -> list[RadialModel | None]:
        """Each camera's radial distortion its matrix goes with, in its order (None: not applied, or an
        older file's: those matrices were solved without one)."""
        out = []
        for cam in self.document["cameras"]:
            d = cam.get("distortion")
            out.append(RadialModel.from_dict(d) if isinstance(d, dict) and d.get("applied") else None)
        return out

    @property
    def marker_to_tip_um(self) -> np.ndarray | None:
        v = self.document.get("marker_to_tip_um")
        return None if v is None else np.asarray(v, dtype=np.float64)


def calibration_document(cal, *, profile, created: dt.datetime | None = None, settings=None,
                         referenced: bool = True) -> dict:
    """The JSON document of a :class:`~fibrobot_core.calibration.run.ManipulatorCalibration`.
    ``referenced``: the manipulator's axes knew their absolute positions (their reference marks found)
    when it was made; one made before is refused when used (:func:`check_calibration`)."""
    created = created or dt.datetime.now(dt.UTC)
    v = cal.validation
    return {
        "format": FORMAT,
        "version": VERSION,
        "created": created.isoformat(timespec="seconds"),
        "manipulator": cal.manipulator,
        "referenced": bool(referenced),
        "rig": {"name": profile.name, "profile": str(profile.source)},
        "zoom": None if cal.zoom is None else round(cal.zoom, 4),
        "um_per_px": None if cal.um_per_px is None else round(cal.um_per_px, 6),
        "focus_steps": cal.focus_steps,
        "partial": cal.partial,
        "point_count": len(cal.observations),
        "cameras": [
            {"name": c.name, "model": c.model, "serial": c.serial, "P": c.P.tolist(),
             "rms_px": round(c.solve.error.rms_px, 4), "max_px": round(c.solve.error.max_px, 4),
             "rejected": c.solve.rejected,
             "jaw_heading_deg": None if c.jaw_heading_deg is None else round(c.jaw_heading_deg, 2),
             "residuals_px": [None if r is None else round(r, 4) for r in c.residuals_px],
             "distortion": None if c.distortion is None else {
                 "k1": c.distortion.k1, "k2": c.distortion.k2, "max_shift_px": round(c.distortion.max_shift_px, 4),
                 "significant": c.distortion.significant, "centre_px": list(c.distortion.centre_px),
                 "max_shift_sigma_px": round(c.distortion.max_shift_sigma_px, 4),
                 "applied": c.distortion.applied}}
            for c in cal.cameras
        ],
        "validation": None if v is None else {
            "mean_um": round(v.mean_um, 4), "max_um": round(v.max_um, 4), "points": v.points, "missed": v.missed,
            "method": v.method, "errors_um": [round(e, 4) for e in v.errors_um]},
        "marker_to_tip_um": None if cal.marker_to_tip_um is None else [round(x, 3) for x in cal.marker_to_tip_um],
        "rotary_axis": None if cal.rotary_axis is None else cal.rotary_axis.to_dict(),
        "points": [{"sensor_um": [round(x, 4) for x in o.measured_um],
                    "image_px": [None if p is None else [round(p[0], 4), round(p[1], 4)] for p in o.image_px]}
                   for o in cal.observations],
        "notes": list(cal.notes),
        "settings": None if settings is None else {k: v for k, v in vars(settings).items()},
    }


class CalibrationStore:
    """A folder of calibration files (one rig's history)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.problems: list[str] = []  # unreadable files met by the last history()

    def save(self, document: dict) -> Path:
        problem = manipulator_problem(document.get("manipulator"))
        if problem:  # the manipulator names the file: only one of the fixed set
            raise BadInputError(f"calibration not saved: {problem}")
        created = dt.datetime.fromisoformat(document["created"])
        zoom = document.get("zoom")
        zoom_part = "nozoom" if zoom is None else f"{zoom:.2f}".rstrip("0").rstrip(".") + "x"
        manipulator = safe_file_part(document["manipulator"], "calibration of manipulator")
        stem = f"{created.strftime('%Y%m%dT%H%M%SZ')}_{manipulator}_{zoom_part}"
        path = unused_path(self.folder, stem)  # (never overwrites history)
        try:
            return write_text_atomically(path, json_text(document, indent=1))
        except OSError as exc:
            raise BadInputError(f"cannot write the calibration to {path}: {exc.strerror or exc}") from exc

    def history(self, manipulator: str | None = None) -> list[StoredCalibration]:
        """Every readable calibration, oldest first (unreadable files are skipped; ``problems`` lists them)."""
        out = []
        self.problems = []
        for path in sorted(self.folder.glob("*.json")):
            try:
                cal = load_calibration(path)
            except BadInputError as exc:
                self.problems.append(str(exc))
                continue
            if manipulator is None or cal.manipulator == manipulator:
                out.append(cal)
        return sorted(out, key=lambda c: c.created)

    def latest(self, manipulator: str, *, zoom: float | None = None,
               refuse_damaged: bool = False) -> StoredCalibration | None:
        """The newest calibration of ``manipulator`` (at ``zoom``).  ``refuse_damaged``: for one to be used,
        a store holding a damaged file is refused, naming it (it may have been the newest, of any
        manipulator: the file cannot say), never passed over for an older one."""
        found = [c for c in self.history(manipulator)
                 if zoom is None or (c.zoom is not None and same_zoom(c.zoom, zoom))]
        if refuse_damaged and self.problems:
            raise BadInputError(f"{self.problems[0].removesuffix(CORRUPT_HINT)}: move it out of {self.folder} (the "
                                "newest usable calibration is taken then) or calibrate again"
                                + (f" ({len(self.problems) - 1} more damaged)" if len(self.problems) > 1 else ""))
        return found[-1] if found else None

    def zooms(self) -> list[float]:
        """The zooms the store holds calibrations at (one value per zoom level), ascending."""
        out: list[float] = []
        for c in self.history():
            if c.zoom is not None and not any(same_zoom(c.zoom, z) for z in out):
                out.append(float(c.zoom))
        return sorted(out)

    def only_zoom(self) -> float | None:
        """The one zoom the store holds calibrations at; refused, naming them, when it holds several."""
        zooms = self.zooms()
        if len(zooms) > 1:
            raise BadInputError(f"the calibrations in {self.folder} are for zooms "
                                f"{', '.join(f'{z:g}X' for z in zooms)}: say which with --zoom")
        return zooms[0] if zooms else None


def load_calibration(path: str | Path) -> StoredCalibration:
    path = Path(path)
    data = read_json(path, "calibration", max_bytes=MAX_CALIBRATION_BYTES, corrupt_hint=CORRUPT_HINT)
    return calibration_from_document(data, path)


def calibration_from_document(data, path: Path | None = None) -> StoredCalibration:
    where = path or "calibration document"
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BadInputError(f"{where} is not a Fibrobot calibration (no \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise BadInputError(f"{where} has calibration format version {data.get('version')!r}; this Fibrobot reads "
                            f"version {VERSION}")
    problem = manipulator_problem(data.get("manipulator"))
    if problem:  # never a file name, nor anything but one of the rig's manipulators
        raise BadInputError(f"{where}: {problem}")
    try:
        dt.datetime.fromisoformat(data["created"])
        if not isinstance(data["cameras"], list) or not data["cameras"]:
            raise ValueError("cameras must be a list of the cameras' matrices")
        for cam in data["cameras"]:
            if not isinstance(cam, dict) or not isinstance(cam.get("name"), str):
                raise ValueError("each camera needs its name and P")
            P = np.asarray(cam["P"], dtype=np.float64)
            if P.shape != (3, 4) or not np.isfinite(P).all():
                raise ValueError(f"camera {cam.get('name')!r}: P must be a finite 3 x 4 matrix")
            d = cam.get("distortion")
            if isinstance(d, dict) and d.get("applied"):
                RadialModel.from_dict(d, f"camera {cam.get('name')!r}'s distortion")
    except (KeyError, TypeError, ValueError) as exc:
        raise BadInputError(f"{where} is damaged: {exc}") from exc
    return StoredCalibration(path=path, document=data)


def check_calibration(cal: StoredCalibration, *, zoom: float | None, profile_name: str | None,
                      max_age_days: float = 30.0, now: dt.datetime | None = None, rig: RigIdentity | None = None,
                      warn: Callable[[str], None] | None = None) -> list[str]:
    """What is wrong with using ``cal`` now, one line each (empty: fine); what only weakens the checks
    (an older file on the simulated rig, a camera without a serial number) goes to ``warn``.

    Another zoom or another rig profile make the matrices wrong, and so do
    cameras exchanged: a stereo calibration whose matrices put its first
    camera east of its second is refused, and with ``rig`` (the rig it is to
    be used on) the manipulator and the cameras' names, order and serial
    numbers must be the rig's.  Age alone only means the rig may have
    drifted (the caller decides whether to refuse or warn)."""
    where = f"calibration {cal.path or cal.manipulator}"
    problems = []
    if rig is not None:
        problems += identity_problems(where, cal.document, rig, warn or _log.warning)
    if not problems:  # (cameras found exchanged by their names or serials: their matrices would only repeat it)
        problems += side_problems(where, cal.document, cal.matrices, cal.camera_names)
    if zoom is not None:
        if cal.zoom is None:
            problems.append(f"calibration {cal.path} records no zoom; the optics are at {zoom:g}X")
        elif not same_zoom(cal.zoom, zoom):
            problems.append(f"calibration {cal.path} was made at {cal.zoom:g}X; the optics are at {zoom:g}X: "
                            "calibrate at this zoom or go back to it")
    rig = cal.document.get("rig", {}).get("name")
    if profile_name is not None and rig != profile_name:
        problems.append(f"calibration {cal.path} is for rig {rig!r}, not {profile_name!r}")
    now = now or dt.datetime.now(dt.UTC)
    age_days = (now - cal.created).total_seconds() / 86400
    if age_days > max_age_days:
        problems.append(f"calibration {cal.path} is {age_days:.0f} days old (limit {max_age_days:g}): calibrate again")
    if cal.document.get("referenced") is False:  # (older files say nothing: made on referenced axes)
        problems.append(f"calibration {cal.path} was made before {cal.manipulator}'s axes were referenced: its "
                        "positions are not absolute and mean nothing after a power cycle: reference the rig "
                        "(Rig > Reference, or fibrobot reference), then calibrate again")
    if cal.document.get("partial"):
        problems.append(f"calibration {cal.path} is partial ({cal.document.get('notes', [''])[0]})")
    return problems
