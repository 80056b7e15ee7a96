"""The rig's compliance and its sensor check, measured against the reference force sensor, with history.

A force test's curve is force against the positioners' travel: the specimen's extension plus the
give of everything in its load path -- each gripper's arm and jaws, and its force sensor.  The
check before a session (:mod:`fibrobot_core.automation.rig_compliance`) pushes each gripper's closed
jaw against a stiff reference of known stiffness; the slope is the gripper's path in series with
the reference, so the gripper's own compliance is ``1 / k_measured - 1 / k_reference`` (µm per µN).
A test subtracts the compliance of the grippers that carry its load (:meth:`RigCompliance.of`).

The same check records the force sensors' tares (what each read unloaded, and its noise) and, for a
gripper with a sensor of its own, the ratio of its reading to the reference's under the same load
(1 for a sensor that reads right).

The store is a folder of JSON files named ``<UTC time>_compliance.json``, never overwritten (as the
force sensors' calibrations, :mod:`fibrobot_core.calibration.force`).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, read_json, unused_path, write_text_atomically

FORMAT = "fibrobot.rig-compliance"
VERSION = 1
CORRUPT_HINT = "; move it out of the folder (an older check is used then) or run the sensor check again"
SENSOR_RATIO_TOLERANCE = 0.03  # a gripper's sensor reading more than 3 % off the reference's is flagged


@dataclass(frozen=True)
class GripperCompliance:
    gripper: str
    compliance_um_per_uN: float  # its load path's own give: its arm and jaws, and its sensor (µm per µN)
    path_stiffness_N_per_m: float  # the slope measured: the path in series with the reference
    fit_rms_uN: float  # the slope's residuals
    samples: int  # the samples it was fitted to
    sensor: str | None = None  # the gripper's own force sensor, checked against the reference
    sensor_ratio: float | None = None  # its reading over the reference's under the same load

    @property
    def sensor_ok(self) -> bool | None:
        return None if self.sensor_ratio is None else abs(self.sensor_ratio - 1.0) <= SENSOR_RATIO_TOLERANCE


@dataclass(frozen=True)
class SensorTare:
    sensor: str
    unloaded_uN: float  # what it read before the tare
    noise_uN: float  # σ of its readings after the tare


@dataclass(frozen=True)
class RigCompliance:
    created: str  # ISO 8601, UTC
    reference: str  # which reference: its sensors' names
    reference_stiffness_N_per_m: float  # its certificate's
    grippers: tuple[GripperCompliance, ...] = ()
    tares: tuple[SensorTare, ...] = ()
    notes: str = ""
    failed: dict = field(default_factory=dict)  # gripper -> why its push was not measured

    def compliance_of(self, gripper: str) -> float | None:
        return next((g.compliance_um_per_uN for g in self.grippers if g.gripper == gripper), None)

    def of(self, grippers) -> float | None:
        """The compliance of a load path through ``grippers`` (in series); None if one was not measured."""
        values = [self.compliance_of(g) for g in grippers]
        return None if not values or any(v is None for v in values) else float(sum(values))

    def to_document(self) -> dict:
        return {"format": FORMAT, "version": VERSION, **asdict(self)}


def compliance_from_document(data: object, where: object = "rig compliance") -> RigCompliance:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BadInputError(f"{where} is not a Fibrobot rig compliance check (no \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise BadInputError(f"{where} has rig compliance format version {data.get('version')!r}; this Fibrobot "
                            f"reads version {VERSION}")
    try:
        grippers = tuple(GripperCompliance(**g) for g in data["grippers"])
        tares = tuple(SensorTare(**t) for t in data.get("tares", ()))
        out = RigCompliance(created=str(data["created"]), reference=str(data["reference"]),
                            reference_stiffness_N_per_m=float(data["reference_stiffness_N_per_m"]),
                            grippers=grippers, tares=tares, notes=str(data.get("notes", "")),
                            failed=dict(data.get("failed", {})))
        dt.datetime.fromisoformat(out.created)
    except (KeyError, TypeError, ValueError) as exc:
        raise BadInputError(f"{where} is damaged: {exc}{CORRUPT_HINT}") from exc
    for g in out.grippers:
        if not (math.isfinite(g.compliance_um_per_uN) and g.compliance_um_per_uN >= 0):
            raise BadInputError(f"{where} is damaged: gripper {g.gripper}'s compliance {g.compliance_um_per_uN!r} "
                                f"µm/µN is not a finite number at least 0{CORRUPT_HINT}")
    return out


class RigComplianceStore:
    """A folder of rig compliance checks (one rig's history; a folder that does not exist is empty)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def save(self, check: RigCompliance) -> Path:
        created = dt.datetime.fromisoformat(check.created).astimezone(dt.UTC)
        stem = f"{created.strftime('%Y%m%dT%H%M%SZ')}_compliance"
        path = unused_path(self.folder, stem)  # (never overwrites history)
        try:
            return write_text_atomically(path, json_text(check.to_document(), indent=1))
        except OSError as exc:
            raise BadInputError(f"cannot write the rig compliance check to {path}: {exc.strerror or exc}") from exc

    def history(self) -> list[tuple[Path, RigCompliance]]:
        """Every check, oldest first; a damaged file is refused, naming it (never passed over for an older one)."""
        out = []
        for path in sorted(self.folder.glob("*_compliance*.json")) if self.folder.is_dir() else []:
            data = read_json(path, "rig compliance check", max_bytes=1024 * 1024, corrupt_hint=CORRUPT_HINT)
            out.append((path, compliance_from_document(data, path)))
        return sorted(out, key=lambda pc: pc[1].created)

    def latest(self) -> RigCompliance | None:
        found = self.history()
        return found[-1][1] if found else None
