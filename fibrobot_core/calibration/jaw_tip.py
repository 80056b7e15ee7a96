"""The jaw's tip in an image under the calibration light, for the
marker-to-tip offset (SPEC 2): the point of the bright jaw silhouette
farthest along the marker's row axis (by the pattern's convention the jaw
points that way, beyond its last row of dots).

The tip is found on the thresholded silhouette, so it sits up to about a
pixel inside the true vertex when the image is blurred; the offset is
measured once per attached pattern and this bias (a few µm) is stated with
it.
"""

from __future__ import annotations

import cv2
import numpy as np

from fibrobot_core.calibration.marker_tracker import MarkerDetection


def find_jaw_tip(image: np.ndarray, marker: MarkerDetection) -> tuple[float, float] | None:
    """(u, v) of the jaw's tip, or None when the silhouette cannot be found
    or reaches the image border in the pointing direction."""
    dots = marker.dots_px
    if (1, 1) not in dots or (0, 1) not in dots:
        return None
    axis = np.subtract(dots[(1, 1)], dots[(0, 1)])
    axis /= np.linalg.norm(axis)
    face_level = _face_level(image, marker)
    if face_level is None:
        return None
    background = float(np.median(image[:: 16, :: 16]))
    threshold = (face_level + background) / 2
    mask = (image > threshold).astype(np.uint8)
    n, labels, _stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    u, v = (int(round(c)) for c in marker.designated_px)
    # the designated dot is dark: start from a face pixel between it and the next dot
    probe = np.round(np.add(marker.designated_px, 0.5 * np.subtract(dots[(0, 2)] if (0, 2) in dots else
                                                                     dots[(1, 1)], marker.designated_px))).astype(int)
    label = labels[probe[1], probe[0]]
    if label == 0:
        return None
    vv, uu = np.nonzero(labels == label)
    reach = (uu - u) * axis[0] + (vv - v) * axis[1]
    far = reach.max()
    tip = reach >= far - 1.0
    tu, tv = float(uu[tip].mean()), float(vv[tip].mean())
    h, w = image.shape
    if tu < 2 or tv < 2 or tu > w - 3 or tv > h - 3:
        return None  # cut by the border: not the tip
    return tu, tv


def _face_level(image: np.ndarray, marker: MarkerDetection) -> float | None:
    """The jaw face's grey level, sampled between the dots."""
    pts = np.array(list(marker.dots_px.values()))
    samples = []
    for a in pts:
        for b in pts:
            d = np.linalg.norm(a - b)
            if 0.5 * marker.pitch_px < d < 1.5 * marker.pitch_px:
                m = np.round((a + b) / 2).astype(int)
                if 0 <= m[1] < image.shape[0] and 0 <= m[0] < image.shape[1]:
                    samples.append(float(image[m[1], m[0]]))
    return float(np.median(samples)) if samples else None
