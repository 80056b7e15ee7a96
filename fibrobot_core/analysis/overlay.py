"""Overlay images: what the analysis saw, drawn on the frame (PNG), with the
wet-mode grasp points or the rule that rejected a fiber."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.analysis.image import AnalysisResult
from fibrobot_core.vision.frames import write_png

#: BGR colours per class
CLASS_COLOURS = {"fiber": (80, 220, 80), "bond": (255, 160, 40), "other": (60, 60, 255)}
END_POINT_COLOUR = (0, 255, 255)
GRASP_COLOUR = (0, 140, 255)  # orange
REJECTED_COLOUR = (90, 90, 230)
BORDERLINE_COLOUR = (0, 120, 255)  # the application's borderline orange (fibrobot_gui.palette), BGR
BRANCH_POINT_COLOUR = (255, 0, 255)


def _display_grey(frame: np.ndarray) -> np.ndarray:
    """8-bit display copy, contrast stretched so dim fibers are visible."""
    a = frame.astype(np.float32)
    hi = float(np.percentile(a, 99.9)) or 1.0
    return np.clip(a * (255.0 / hi), 0, 255).astype(np.uint8)


def outline_px(obj) -> np.ndarray:
    """An object's segmentation outline(s) as (u, v) of the full frame, each
    contour closed and followed by a NaN row (one polyline item draws them all)."""
    u0, v0, _u1, _v1 = obj.bbox_px
    contours, _ = cv2.findContours(obj.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    parts = []
    for c in contours:
        pts = c[:, 0, :].astype(float) + (u0, v0)
        parts.append(np.vstack([pts, pts[:1], [np.nan, np.nan]]))
    return np.vstack(parts) if parts else np.empty((0, 2))


def render_overlay(frame: np.ndarray, result: AnalysisResult) -> np.ndarray:
    """BGR uint8 image: outlines and skeletons coloured by class (fibers that
    cannot be grasped in red-violet, borderline ones in orange), end points (yellow), branch points
    (magenta), object ids, and in wet mode the chosen grasp points (orange, N
    and S) or the rule that rejected the fiber."""
    grey = _display_grey(frame)
    out = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    radius = max(3, round(max(frame.shape) / 400))
    line = max(1, round(max(frame.shape) / 1500))
    font_scale = max(0.35, max(frame.shape) / 2500)
    for obj in result.objects:
        colour = CLASS_COLOURS.get(obj.object_class, (200, 200, 200))
        if obj.object_class == "fiber" and obj.wet_grasp is not None and not obj.wet_grasp.graspable:
            colour = REJECTED_COLOUR
        if obj.wet_grasp is not None and obj.wet_grasp.borderline:
            colour = BORDERLINE_COLOUR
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
        grasp = obj.wet_grasp
        if grasp is not None and grasp.borderline:
            label += f" borderline ({grasp.borderline_rule})"
        if grasp is not None and grasp.graspable:
            label += " graspable"
            for name, (u, v) in zip(("N", "S"), grasp.grasp_points_px):
                centre = (int(round(u)), int(round(v)))
                cv2.drawMarker(out, centre, GRASP_COLOUR, cv2.MARKER_CROSS, 4 * radius, line + 1)
                cv2.putText(out, name, (centre[0] + 2 * radius, centre[1] - radius),
                            cv2.FONT_HERSHEY_SIMPLEX, font_scale, GRASP_COLOUR, line)
        elif grasp is not None and not grasp.borderline:
            label += f" x {grasp.failed_rule}"
        cv2.putText(out, label, (u0, max(12, v0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, font_scale, colour, line)
    return out


def write_overlay(path: str | Path, frame: np.ndarray, result: AnalysisResult) -> None:
    write_png(path, render_overlay(frame, result), compression=1)
