"""What a calibration was made with, and whether that is the rig it is used on (issue 19).

A calibration's matrices hold only for the cameras they were solved with,
in the order they were solved: camera 1's matrix used for camera 2's image
puts every point in the wrong place (with the cameras exchanged, a cycle
drove N's jaw below the glass).  So every calibration stores each camera's
identity (the profile's name, and the model and serial number the camera
reports: GenICam's ``DeviceModelName`` and ``DeviceSerialNumber``; the
simulated cameras have serials of their own), and when it is loaded they
are compared with the rig's cameras, in the profile's order.

The manipulator a calibration is of comes from a fixed set, and must be one
of the rig's; it is never used as a file name (a field of an input file
names nothing on disk).

Older files, made before the identities were stored, cannot be checked: on
the simulated rig they are accepted with a warning; on a real rig they are
refused until the manipulator is calibrated again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: the platform's manipulators (SPEC 1: North, South, West)
MANIPULATORS = ("N", "S", "W")
RECALIBRATE = "recalibrate (fibrobot calibrate, or Rig > Calibrate in the application)"


@dataclass(frozen=True)
class CameraIdentity:
    """One camera: the profile's ``name`` for it, and the ``model`` and ``serial`` number the device
    reports ("" when it reports none, as a replay of recorded frames does)."""

    name: str
    model: str = ""
    serial: str = ""


@dataclass(frozen=True)
class RigIdentity:
    """What a calibration must have been made on: the rig profile's name and layout, its cameras in
    the profile's order, its manipulators; ``simulated``: the built-in simulator's rig."""

    profile_name: str
    layout: str
    cameras: tuple[CameraIdentity, ...]
    manipulators: tuple[str, ...]
    simulated: bool


def manipulator_problem(value) -> str | None:
    """Why ``value`` cannot be a calibration's manipulator (None: it can)."""
    if isinstance(value, str) and value in MANIPULATORS:
        return None
    return (f"manipulator {value!r} is not one of {', '.join(MANIPULATORS)} (the file is damaged, or not "
            "Fibrobot's): use another calibration or recalibrate")


def stored_identities(document: dict) -> list[CameraIdentity | None]:
    """The identities a calibration document stores, in its camera order (None: an older file's camera,
    stored without its serial number)."""
    out: list[CameraIdentity | None] = []
    for cam in document.get("cameras", []):
        serial = cam.get("serial")
        out.append(None if not isinstance(serial, str) else
                   CameraIdentity(str(cam.get("name", "")), str(cam.get("model", "")), serial))
    return out


def identity_problems(where: str, document: dict, rig: RigIdentity,
                      warn: Callable[[str], None]) -> list[str]:
    """What stops the calibration ``document`` (read from ``where``) from being used on ``rig``, one line
    each; what only weakens the check goes to ``warn``."""
    problems = []
    manipulator = document.get("manipulator")
    if manipulator not in rig.manipulators:
        problems.append(f"{where} is a calibration of manipulator {manipulator}; this rig ({rig.profile_name}) "
                        f"has {', '.join(rig.manipulators)}")
    names = [str(c.get("name", "")) for c in document.get("cameras", [])]
    rig_names = [c.name for c in rig.cameras]
    if len(names) != len(rig_names):
        return problems + [f"{where} was made with {len(names)} cameras; this rig ({rig.profile_name}, layout "
                           f"{rig.layout}) has {len(rig_names)}: calibrate on this rig"]
    if names != rig_names:
        if sorted(names) == sorted(rig_names):
            return problems + [f"{where} has {_exchanged(names, rig_names)} exchanged (its cameras: "
                               f"{', '.join(names)}; the rig profile's: {', '.join(rig_names)}): {RECALIBRATE}, "
                               "or give the calibration made with the profile's camera order"]
        return problems + [f"{where} was made with cameras {', '.join(names)}; this rig's are "
                           f"{', '.join(rig_names)}: {RECALIBRATE}, or use the rig profile it was made with"]
    stored = stored_identities(document)
    if any(s is None for s in stored):
        older = (f"{where} records no camera serial numbers (made before Fibrobot stored them), so it cannot "
                 "be checked against this rig's cameras")
        if rig.simulated:
            warn(f"{older}: accepted on the simulated rig; recalibrate to store them")
        else:
            problems.append(f"{older}: {RECALIBRATE}")
        return problems
    unknown = [c.name for c in rig.cameras if not c.serial]
    if unknown:
        warn(f"{', '.join(unknown)} report no serial number (replayed frames?): {where} is checked by the "
             "cameras' names and positions only")
    wrong = [k for k, (s, c) in enumerate(zip(stored, rig.cameras)) if c.serial and s.serial != c.serial]
    if not wrong:
        return problems
    made = ", ".join(f"{s.name} = serial {s.serial or 'none'}" for s in stored)
    now = ", ".join(f"{c.name} = {c.serial or 'no serial'}" for c in rig.cameras)
    stored_serials = [s.serial for s in stored]
    rig_serials = [c.serial for c in rig.cameras]
    if sorted(stored_serials) == sorted(rig_serials):
        by_serial = [stored[stored_serials.index(c.serial)].name for c in rig.cameras]
        problems.append(f"{where} has {_exchanged(by_serial, rig_names)} exchanged: it was made with {made}; on "
                        f"this rig {now}: put the profile's serial numbers back, or {RECALIBRATE}")
    else:
        problems.append(f"{where} was made with other cameras ({made}); on this rig {now}: {RECALIBRATE} with "
                        "these cameras, or put the calibration's cameras back")
    return problems


def cameras_disagree(calibrations: dict) -> str | None:
    """Why calibrations of several manipulators, used together, were not made with the same cameras
    (None: they were, as far as they record it)."""
    first_name, first = None, None
    for name, cal in calibrations.items():
        ids = stored_identities(cal.document)
        names = [c.get("name") for c in cal.document.get("cameras", [])]
        if first is None:
            first_name, first = name, (names, ids)
            continue
        if names != first[0]:
            return (f"the calibrations of {first_name} ({', '.join(map(str, first[0]))}) and {name} "
                    f"({', '.join(map(str, names))}) are of different cameras: {RECALIBRATE}")
        for a, b in zip(first[1], ids):
            if a is not None and b is not None and a.serial and b.serial and a.serial != b.serial:
                return (f"the calibrations of {first_name} and {name} were made with different cameras as "
                        f"{a.name} (serial {a.serial}, serial {b.serial}): {RECALIBRATE}")
    return None


def _exchanged(order: list[str], expected: list[str]) -> str:
    """"camera 1 and camera 2": the cameras not where ``expected`` has them."""
    moved = [n for n, e in zip(order, expected) if n != e]
    return " and ".join(sorted(moved)) if moved else "cameras"
