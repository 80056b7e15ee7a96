"""Overlay images: what the analysis saw, drawn on the frame (PNG)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.vision.pipeline import AnalysisResult

#: BGR colours per class
CLASS_COLOURS = {"fiber": (80, 220, 80), "bond": (255, 160, 40), "other": (60, 60, 255)}
END_POINT_COLOUR = (0, 255, 255)
BRANCH_POINT_COLOUR = (255, 0, 255)


def _display_grey(frame: np.ndarray) -> np.ndarray:
    """8-bit display copy, contrast stretched so dim fibers are visible."""
    a = frame.astype(np.float32)
    hi = float(np.percentile(a, 99.9)) or 1.0
    return np.clip(a * (255.0 / hi), 0, 255).astype(np.uint8)


def render_overlay(frame: np.ndarray, result: AnalysisResult) -> np.ndarray:
    """BGR uint8 image: outlines and skeletons coloured by class, end points
    (yellow) and branch points (magenta), object ids."""
    grey = _display_grey(frame)
    out = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    radius = max(3, round(max(frame.shape) / 400))
    line = max(1, round(max(frame.shape) / 1500))
    font_scale = max(0.35, max(frame.shape) / 2500)
    for obj in result.objects:
        colour = CLASS_COLOURS.get(obj.object_class, (200, 200, 200))
        u0, v0, _u1, _v1 = obj.bbox_px
        contours, _ = cv2.findContours(obj.mask.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, colour, line, offset=(u0, v0))
        rows, cols = np.nonzero(obj.skeleton)
        out[rows + v0, cols + u0] = colour
        for u, v in obj.end_points_px:
            cv2.circle(out, (int(u), int(v)), radius, END_POINT_COLOUR, line)
        for u, v in obj.branch_points_px:
            cv2.circle(out, (int(u), int(v)), radius, BRANCH_POINT_COLOUR, line)
        label = f"{obj.id} {obj.object_class}"
        cv2.putText(out, label, (u0, max(12, v0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, font_scale, colour, line)
    return out


def write_overlay(path: str | Path, frame: np.ndarray, result: AnalysisResult) -> None:
    image = render_overlay(frame, result)
    if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
        raise OSError(f"could not write overlay {path}")
