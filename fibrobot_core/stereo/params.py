"""Parameters of the 3D reconstruction of a fiber (SPEC 6.1): the matching
method, the curvature method's step k and window w, and when a
reconstruction is trusted."""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.params import param


@dataclass(frozen=True)
class StereoParams:
    """The 3D reconstruction of a fiber (SPEC 6.1): how the two views' paths are matched, the curvature
    method's step k and window w, and when a reconstruction is trusted."""

    method: str = param(
        "auto", unit="", choices=("auto", "epipolar", "curvature"),
        doc="how the two views' paths are matched: the dense epipolar match, the thesis's curvature change "
            "points, or auto (epipolar when consistent, else curvature)",
    )
    k_um: float = param(
        40.0, unit="µm", min=1.0, max=1000.0,
        doc="curvature method: step k of the turning angle along the path (SPEC 6.1)",
    )
    w_um: float = param(
        20.0, unit="µm", min=0.0, max=1000.0,
        doc="curvature method: window w the curvature signal is smoothed over (SPEC 6.1)",
    )
    max_residual_px: float = param(
        1.0, unit="px", min=0.05, max=50.0,
        doc="a reconstruction is trusted when its median reprojection residual is at most this",
    )
    max_uncertainty_um: float = param(
        10.0, unit="µm", min=0.1, max=1000.0,
        doc="... and at most max_uncertain_share of its points are less certain than this",
    )
    max_uncertain_share: float = param(
        0.1, unit="", min=0.0, max=1.0, doc="the share of a curve that may be less certain than max_uncertainty_um",
    )

    def trust(self) -> dict:
        """When a reconstruction is trusted: the keyword arguments of a bond's (its method is fixed)."""
        return {"max_residual_px": self.max_residual_px, "max_uncertainty_um": self.max_uncertainty_um,
                "max_uncertain_share": self.max_uncertain_share}

    def keywords(self) -> dict:
        """The keyword arguments of :func:`~fibrobot_core.stereo.reconstruct.reconstruct_curve`."""
        return {"method": self.method, "k_um": self.k_um, "w_um": self.w_um, "max_residual_px": self.max_residual_px,
                "max_uncertainty_um": self.max_uncertainty_um, "max_uncertain_share": self.max_uncertain_share}
