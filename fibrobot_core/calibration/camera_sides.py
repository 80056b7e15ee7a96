"""Which camera is west of the other, from a stereo calibration's matrices alone (issue 19).

Fibrobot II's two cameras face each other across the sample, camera 1 west
looking east, camera 2 east looking west (SPEC 1; a stereo rig profile
lists its west camera first).  A calibration whose matrices say otherwise
has its cameras exchanged, and every point it triangulates is wrong.

Each camera's centre is the null point of its matrix, ``C = -M^-1 p4``
(Hartley & Zisserman 6.2.4; M the left 3x3 block, p4 the last column).
"East" in the calibration's frame (each manipulator's frame is turned
differently on the rig) is the way the image rows run on the glass: the
images have north at the top row, so their +u is east.  Camera 2's centre
must then lie east of camera 1's.  The matrices are in front of the
sample by some 86 mm and 44 mm apart: the decision does not hang on a
fraction of a pixel.
"""

from __future__ import annotations

import numpy as np


def camera_centre(P) -> np.ndarray:
    """The camera centre ``-M^-1 p4`` of a finite projective camera (its frame's units)."""
    P = np.asarray(P, dtype=np.float64)
    return -np.linalg.solve(P[:, :3], P[:, 3])


def image_east(P, at) -> np.ndarray:
    """The horizontal unit vector (x, y) along which the image's u grows at the point ``at``."""
    P = np.asarray(P, dtype=np.float64)
    X = np.append(np.asarray(at, dtype=np.float64), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # a point on the focal plane: NaN, refused by the caller
        w = P[2] @ X
        grad = (P[0, :3] - (P[0] @ X / w) * P[2, :3]) / w
        return grad[:2] / np.linalg.norm(grad[:2])


def _looked_at(document: dict, matrices: list[np.ndarray], centres: list[np.ndarray]) -> np.ndarray:
    """Where the cameras saw the marker (the calibration points' centroid), else where their principal
    axes pass closest to each other."""
    points = [p.get("sensor_um") for p in document.get("points") or [] if isinstance(p, dict)]
    points = [p for p in points if isinstance(p, list) and len(p) == 3]
    if points:
        return np.mean(np.asarray(points, dtype=np.float64), axis=0)
    d = [P[2, :3] / np.linalg.norm(P[2, :3]) for P in matrices]
    a, b = centres
    # closest points of the lines a + s d0 and b + t d1
    m = np.array([[d[0] @ d[0], -d[0] @ d[1]], [d[0] @ d[1], -d[1] @ d[1]]])
    s, t = np.linalg.lstsq(m, np.array([(b - a) @ d[0], (b - a) @ d[1]]), rcond=None)[0]
    return (a + s * d[0] + b + t * d[1]) / 2


def east_of_first_um(document: dict, matrices: list[np.ndarray]) -> float:
    """How far the second camera's centre lies east of the first's (µm, negative: west), east being the
    way both images' rows run on the glass; :class:`ValueError` when the matrices cannot tell."""
    try:
        centres = [camera_centre(P) for P in matrices]
        at = _looked_at(document, matrices, centres)
        east = [image_east(P, at) for P in matrices]
    except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError):
        raise ValueError("its camera matrices have no camera centre (singular)") from None
    if not all(np.isfinite(e).all() for e in east) or not all(np.isfinite(c).all() for c in centres):
        raise ValueError("its camera matrices do not see the calibration points")
    if east[0] @ east[1] <= 0:
        raise ValueError("the two cameras' image rows run opposite ways on the glass (one image is turned or "
                         "mirrored, or the matrices are not of these cameras)")
    e = (east[0] + east[1]) / np.linalg.norm(east[0] + east[1])
    return float((centres[1] - centres[0])[:2] @ e)


def side_problems(where: str, document: dict, matrices: list[np.ndarray], names: list[str]) -> list[str]:
    """Why a two-camera calibration's matrices do not put its first camera west of its second (empty: they
    do; a calibration of one camera has no sides)."""
    if len(matrices) != 2:
        return []
    try:
        ahead_um = east_of_first_um(document, matrices)
    except ValueError as exc:
        return [f"{where}: {exc}: recalibrate"]
    if ahead_um > 0:
        return []
    return [f"{where}: its matrices put {names[0]} east of {names[1]} (by {-ahead_um / 1000:.1f} mm), but a stereo "
            f"rig's first camera is the west one: the cameras are exchanged in this calibration or in the rig "
            "profile; recalibrate, or put the profile's [[cameras]] back in their order"]
