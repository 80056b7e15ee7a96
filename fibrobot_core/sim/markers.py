"""Gripper jaws with their dot-grid markers, as the simulated cameras see
them under the calibration light (SPEC 1 and 5).

The pattern (:mod:`fibrobot_core.calibration.marker_pattern`) is a grid of
dark dots (75 µm, pitch 250 µm) on the jaw's top face with one corner dot
missing as the orientation mark.  Under the polarized backlight the
jaws are invisible (they do not polarize), so they are drawn only when the
calibration light is on.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.calibration.marker_pattern import MarkerPattern


@dataclass(frozen=True)
class JawMarker:
    """A jaw's top face in the stage frame: the pattern's origin (the missing
    corner) at ``origin_um`` (x, y, z), turned by ``heading_deg`` about z."""

    origin_um: tuple[float, float, float]
    heading_deg: float
    pattern: MarkerPattern = MarkerPattern()
    margin_um: float = 150.0  # jaw face beyond the outer dots
    tip_um: tuple[float, float, float] | None = None  # the jaw's tip (stage frame), beyond the last row
    finger_width_um: float = 300.0  # where the jaw narrows from the face to the tip

    def _to_stage(self, local: np.ndarray) -> np.ndarray:
        a = np.radians(self.heading_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        xy = local @ rot.T + np.asarray(self.origin_um[:2])
        return np.column_stack([xy, np.full(len(xy), self.origin_um[2])])

    def dots_um(self) -> np.ndarray:
        return self._to_stage(self.pattern.dots_local_um())

    def designated_um(self) -> np.ndarray:
        return self._to_stage(self.pattern.designated_local_um()[None, :])[0]

    def face_um(self) -> np.ndarray:
        p, m = self.pattern, self.margin_um
        w, h = (p.cols - 1) * p.pitch_um, (p.rows - 1) * p.pitch_um
        corners = np.array([[-m, -m], [w + m, -m], [w + m, h + m], [-m, h + m]])
        return self._to_stage(corners)

    def finger_um(self) -> np.ndarray:
        """The tapered end of the jaw: two points on the face's far edge
        (beyond the last row, at the face's height) and the tip."""
        p, m = self.pattern, self.margin_um
        a = np.radians(self.heading_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        tip_local = np.linalg.solve(rot, np.asarray(self.tip_um[:2]) - np.asarray(self.origin_um[:2]))
        edge_y = (p.rows - 1) * p.pitch_um + m
        half = self.finger_width_um / 2
        base = self._to_stage(np.array([[tip_local[0] - half, edge_y], [tip_local[0] + half, edge_y]]))
        return np.vstack([base, [self.tip_um]])

    def outline_um(self) -> np.ndarray:
        """Every corner of the jaw as drawn (face, and the finger if any)."""
        face = self.face_um()
        return face if self.tip_um is None else np.vstack([face, self.finger_um()])

    def draw(self, image: np.ndarray, project, um_per_px: float, face_grey: int = 200, dot_grey: int = 25) -> None:
        """Draw the jaw face and its dots into a uint8 image (in place)."""
        shift = 4
        face = np.round(project(self.face_um()) * (1 << shift)).astype(np.int32)
        cv2.fillConvexPoly(image, face.reshape(-1, 1, 2), face_grey, cv2.LINE_AA, shift)
        if self.tip_um is not None:
            finger = np.round(project(self.finger_um()) * (1 << shift)).astype(np.int32)
            cv2.fillConvexPoly(image, finger.reshape(-1, 1, 2), face_grey, cv2.LINE_AA, shift)
        radius = self.pattern.dot_diameter_um / 2 / um_per_px
        for uv in project(self.dots_um()):
            centre = tuple(int(round(c * (1 << shift))) for c in uv)
            cv2.circle(image, centre, int(round(radius * (1 << shift))), dot_grey, -1, cv2.LINE_AA, shift)
