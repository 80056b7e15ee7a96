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

    def draw(self, image: np.ndarray, project, um_per_px: float, face_grey: int = 200, dot_grey: int = 25) -> None:
        """Draw the jaw face and its dots into a uint8 image (in place)."""
        shift = 4
        face = np.round(project(self.face_um()) * (1 << shift)).astype(np.int32)
        cv2.fillConvexPoly(image, face.reshape(-1, 1, 2), face_grey, cv2.LINE_AA, shift)
        radius = self.pattern.dot_diameter_um / 2 / um_per_px
        for uv in project(self.dots_um()):
            centre = tuple(int(round(c * (1 << shift))) for c in uv)
            cv2.circle(image, centre, int(round(radius * (1 << shift))), dot_grey, -1, cv2.LINE_AA, shift)
