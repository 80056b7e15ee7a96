"""Stereo reconstruction of fibers from two calibrated views (SPEC 6).

    from fibrobot_core.stereo import reconstruct_curve
    r = reconstruct_curve(P1, P2, path1_px, path2_px)   # r.centerline_um (N, 3), r.uncertainty_um (N,)
"""

from fibrobot_core.stereo.reconstruct import CurveReconstruction, reconstruct_curve

__all__ = ["CurveReconstruction", "reconstruct_curve"]
