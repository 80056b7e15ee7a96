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


def isolated_outliers(frame: np.ndarray, delta: float) -> np.ndarray:
    """(K, 2) row, column of the pixels more than ``delta`` (in the frame's
    grey levels) above all eight neighbours or below all of them; the frame's
    border pixels are judged on the neighbours they have (mirrored).

    Such a pixel departs from its 3x3 mean by more than 8/9 ``delta``, which
    a box filter finds in one pass; only those candidates are checked
    against their eight neighbours one by one."""
    if frame.shape[0] < 3 or frame.shape[1] < 3:
        return np.empty((0, 2), dtype=np.int64)
    margin = max(0, int(np.floor(8 * delta / 9 - 1)))
    departure = cv2.absdiff(frame, cv2.blur(frame, (3, 3), borderType=cv2.BORDER_REFLECT_101))
    candidates = cv2.findNonZero((departure > margin).view(np.uint8))
    if candidates is None:
        return np.empty((0, 2), dtype=np.int64)
    rc = candidates.reshape(-1, 2)[:, ::-1].astype(np.int64)
    neighbours = _neighbours(frame, rc).astype(np.int64)
    p = frame[rc[:, 0], rc[:, 1]].astype(np.int64)
    outlier = (p > neighbours.max(axis=1) + delta) | (p < neighbours.min(axis=1) - delta)
    return rc[outlier]


def _neighbours(frame: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """(K, 8) the eight neighbours of each pixel, mirrored at the border."""
    h, w = frame.shape
    out = []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                r, c = np.abs(rc[:, 0] + dr), np.abs(rc[:, 1] + dc)
                r = np.where(r >= h, 2 * (h - 1) - r, r)
                c = np.where(c >= w, 2 * (w - 1) - c, c)
                out.append(frame[r, c])
    return np.stack(out, axis=1)


def repair(frame: np.ndarray, defects_rc: np.ndarray) -> np.ndarray:
    """A copy of ``frame`` with each defect replaced by the median of its
    eight neighbours (``frame`` itself when there is none)."""
    if len(defects_rc) == 0:
        return frame
    neighbours = _neighbours(frame, defects_rc)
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
