"""Sensor defects: hot and dead pixels found as isolated single-pixel
outliers, and their repair before the analysis (issue 15).

The optics blur every real feature over several pixels (the point spread
function's sigma is about a pixel), so a pixel far above *all* of its eight
neighbours (hot) or far below all of them (dead) is the sensor's, not the
sample's.  A repaired pixel takes the median of its eight neighbours.  The
flat field's :meth:`~fibrobot_core.vision.illumination.FlatField.defect_map`
adds the defects its dark and backlight frames show.
"""

from __future__ import annotations

import cv2
import numpy as np

_RING = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.uint8)


def isolated_outliers(frame: np.ndarray, delta: float) -> np.ndarray:
    """(K, 2) row, column of the pixels more than ``delta`` (in the frame's
    grey levels) above all eight neighbours or below all of them; the frame's
    border pixels are judged on the neighbours they have."""
    d = int(min(round(delta), np.iinfo(frame.dtype).max))
    ring_max = cv2.dilate(frame, _RING, borderType=cv2.BORDER_REFLECT_101)
    hot = cv2.compare(frame, cv2.add(ring_max, np.full_like(ring_max, d)), cv2.CMP_GT)
    ring_min = cv2.erode(frame, _RING, borderType=cv2.BORDER_REFLECT_101)
    dead = cv2.compare(frame, cv2.subtract(ring_min, np.full_like(ring_min, d)), cv2.CMP_LT)
    found = cv2.findNonZero(cv2.bitwise_or(hot, dead))
    if found is None:
        return np.empty((0, 2), dtype=np.int64)
    return found.reshape(-1, 2)[:, ::-1].astype(np.int64)


def repair(frame: np.ndarray, defects_rc: np.ndarray) -> np.ndarray:
    """A copy of ``frame`` with each defect replaced by the median of its
    eight neighbours (``frame`` itself when there is none)."""
    if len(defects_rc) == 0:
        return frame
    h, w = frame.shape
    padded = np.pad(frame, 1, mode="reflect")
    r, c = defects_rc[:, 0] + 1, defects_rc[:, 1] + 1
    neighbours = np.stack([padded[r + dr, c + dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc], axis=1)
    out = frame.copy()
    out[defects_rc[:, 0], defects_rc[:, 1]] = np.median(neighbours, axis=1).astype(frame.dtype)
    return out


def repair_defects(frame: np.ndarray, delta: float, known: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """The frame with its isolated outliers (more than ``delta`` grey levels
    from all neighbours; 0: none) and the ``known`` defects (a bool map, e.g.
    the flat field's) repaired, and how many pixels were."""
    found = isolated_outliers(frame, delta) if delta > 0 else np.empty((0, 2), dtype=np.int64)
    if known is not None and known.shape == frame.shape and known.any():
        found = np.unique(np.concatenate([found, np.argwhere(known)]), axis=0)
    return repair(frame, found), len(found)
