"""Small drawn frames for tests: bright strokes on the dark backlight."""

from __future__ import annotations

import cv2
import numpy as np


def frame(shape=(200, 300), background=10, seed=0, noise=2.0):
    rng = np.random.default_rng(seed)
    img = rng.normal(background, noise, size=shape)
    return img


def stroke(img, points, width_px, grey):
    """Draw a polyline of ``points`` (u, v) with ``width_px`` and ``grey``."""
    canvas = np.zeros(img.shape, np.float32)
    pts = np.round(np.asarray(points, float) * 16).astype(np.int32)
    for a, b in zip(pts[:-1], pts[1:]):
        cv2.line(canvas, tuple(int(x) for x in a), tuple(int(x) for x in b), float(grey), width_px, cv2.LINE_8, 4)
    np.maximum(img, cv2.GaussianBlur(canvas, (0, 0), 1.0), out=img)
    return img


def to_uint8(img):
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def half_max_width(img, column):
    """True width of a horizontal stroke: pixels of a column at or above half
    its peak above background (where a blurred edge really is)."""
    col = np.asarray(img, float)[:, column]
    base = np.median(col)
    return int(np.count_nonzero(col - base >= (col.max() - base) / 2))
