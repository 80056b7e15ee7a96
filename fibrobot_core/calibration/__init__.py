"""Calibration (SPEC 5): camera matrices by normalized DLT with the
manipulator as the calibration rig, triangulation, marker tracking, the
calibration run and the calibration store.

Public names lab scripts can rely on::

    from fibrobot_core.calibration import dlt, triangulate
    P = dlt(image_points, world_points)          # (N, 2), (N, 3) -> (3, 4), unit Frobenius norm
    X = triangulate([P1, P2], [uv1, uv2])        # -> (N, 3); NaN where fewer than two views see a point
"""

from fibrobot_core.calibration.camera_matrix import (
    Decomposition,
    ReprojectionError,
    decompose,
    dlt,
    normalizing_transform,
    project,
    reprojection_error,
)
from fibrobot_core.calibration.robust import RadialDistortion, RobustSolve, estimate_radial_distortion, robust_dlt
from fibrobot_core.calibration.triangulation import transfer_point, triangulate

__all__ = [
    "Decomposition",
    "RadialDistortion",
    "ReprojectionError",
    "RobustSolve",
    "decompose",
    "dlt",
    "estimate_radial_distortion",
    "normalizing_transform",
    "project",
    "reprojection_error",
    "robust_dlt",
    "transfer_point",
    "triangulate",
]
