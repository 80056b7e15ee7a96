"""The targets a session has given up on: failed once, not chosen again on this sample (no Qt).

Detection ids renumber at every detection, and the stage turns between
cycles, so a target is known by where it lies on the sample: a fiber by its
centroid (the mean of its centerline) and its length, a bond by its bond
point, in the sample's own frame (the glass plane with the stage turned back
to 0°, through the calibrated rotary axis).  A re-detected object of the
same kind within :data:`SAME_TARGET_UM` of a skipped one (and, a fiber,
within :data:`SAME_LENGTH_SHARE` of its length) is that target.  Without a
calibrated rotary axis a position cannot be carried across a turn: it then
matches only while the stage is at the angle it was seen at.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from fibrobot_core.calibration.rotary_axis import rotate_about_axis

#: a re-detected object this close (µm, glass plane, sample frame) to a skipped target is that target:
#: a failed grasp moves a fiber by a few tens of µm at most; fibers lie further apart than this
SAME_TARGET_UM = 100.0
#: and, a fiber, of a length within this share of the skipped one's (two crossing fibers share a centroid)
SAME_LENGTH_SHARE = 0.25
#: without a calibrated rotary axis, a position is compared only at the stage angle it was seen at (deg)
SAME_ANGLE_DEG = 0.05


@dataclass(frozen=True)
class Place:
    """Where a target lies: its kind, its point in the sample's frame (µm), its length, the stage angle."""

    kind: str
    where_um: tuple[float, float]
    length_um: float
    angle_deg: float
    on_axis: bool  # the point was carried to the sample's frame by the calibrated rotary axis

    def same_as(self, other: Place, tolerance_um: float = SAME_TARGET_UM) -> bool:
        if self.kind != other.kind:
            return False
        if not (self.on_axis and other.on_axis) and abs(self.angle_deg - other.angle_deg) > SAME_ANGLE_DEG:
            return False
        if self.kind == "fiber" and abs(self.length_um - other.length_um) > SAME_LENGTH_SHARE * other.length_um:
            return False
        return float(np.hypot(self.where_um[0] - other.where_um[0], self.where_um[1] - other.where_um[1])) \
            <= tolerance_um


def place_of(candidate, frames, angle_deg: float) -> Place:
    """Where ``candidate`` (seen with the stage at ``angle_deg``) lies on the sample."""
    point = candidate.centroid_um if candidate.bond_point_um is None else np.asarray(candidate.bond_point_um)
    axis = frames["N"].rotary_axis
    on_axis = axis is not None
    if on_axis and abs(angle_deg) > 0.0:
        point = rotate_about_axis(np.asarray(point, dtype=float)[None], axis.centre_um, axis.direction,
                                  -angle_deg)[0]
    return Place(candidate.kind, (round(float(point[0]), 2), round(float(point[1]), 2)),
                 round(float(candidate.length_um), 2), round(float(angle_deg), 4), on_axis)


@dataclass(frozen=True)
class SkippedTarget:
    place: Place
    cause: str  # why its cycle failed
    target_id: object  # its detection id when it failed (ids renumber: for the log only)
    attempt: int  # the session's attempt that failed on it

    def to_dict(self) -> dict:
        return {"kind": self.place.kind, "where_um": list(self.place.where_um), "length_um": self.place.length_um,
                "cause": self.cause, "target_id": self.target_id, "attempt": self.attempt}

    def describe(self) -> str:
        x, y = self.place.where_um
        return f"{self.place.kind} at ({x:.0f}, {y:.0f}) µm: {self.cause}"


class SkipList:
    """Failed targets of the sample on the stage, each with its cause; ``on_change(entries)`` after a change.
    Safe from any thread (the GUI's Clear goes at once, also while a session runs)."""

    def __init__(self, tolerance_um: float = SAME_TARGET_UM, on_change=None):
        self.tolerance_um = tolerance_um
        self._entries: list[SkippedTarget] = []
        self._lock = threading.Lock()
        self.on_change = on_change or (lambda entries: None)

    @property
    def entries(self) -> list[SkippedTarget]:
        return list(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def add(self, place: Place, cause: str, target_id=None, attempt: int = 0) -> SkippedTarget:
        entry = SkippedTarget(place, cause, target_id, attempt)
        with self._lock:
            self._entries = [e for e in self._entries if not e.place.same_as(place, self.tolerance_um)] + [entry]
            now = list(self._entries)
        self.on_change(now)
        return entry

    def find(self, place: Place) -> SkippedTarget | None:
        """The skipped target that lies at ``place`` (None: it is not skipped)."""
        return next((e for e in self._entries if place.same_as(e.place, self.tolerance_um)), None)

    def clear(self) -> int:
        """The operator's Clear (and a new sample): every target may be chosen again; how many were skipped."""
        with self._lock:
            n, self._entries = len(self._entries), []
        if n:
            self.on_change([])
        return n
