"""Parameters of the 2D image processing: segmentation and skeleton (SPEC 3;
defaults from SPEC and Table V)."""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.errors import ParameterError
from fibrobot_core.params import param


@dataclass(frozen=True)
class SegmentationParams:
    """Thresholds are on the 8-bit grey scale; 16-bit images scale them."""

    method: str = param(
        "iterative", unit="", choices=("iterative", "global"),
        doc="'iterative': per-object highest intact threshold (SPEC 3.1); 'global': one threshold",
    )
    global_threshold: int = param(30, unit="grey (8-bit)", min=1, max=255, doc="T of the global method (Table V)")
    t_low: int = param(20, unit="grey (8-bit)", min=1, max=254, doc="threshold that defines the objects")
    t_high: int = param(160, unit="grey (8-bit)", min=2, max=255, doc="first threshold tried per object")
    t_step: int = param(5, unit="grey (8-bit)", min=1, max=100, doc="step of the descending search (delta T)")
    intact_fraction: float = param(
        0.95, unit="", min=0.5, max=1.0,
        doc="intact: one piece covers this share of the T_low object's skeleton and of each of its branches",
    )
    min_fragment_px: int = param(
        20, unit="px", min=1, max=100000,
        doc="pieces smaller than this are ignored when counting components and dropped",
    )
    edge_fraction: float = param(
        0.5, unit="", min=0.0, max=0.95,
        doc="iterative method: object edge where the grey level falls to this share of the fiber's "
        "local ridge brightness (0.5: the half maximum, the true edge of a blurred fiber; 0: off)",
    )
    max_hole_px: int = param(
        30, unit="px", min=0, max=100000,
        doc="holes up to this area inside an object are noise and are filled (0: keep all)",
    )
    denoise_px: int = param(
        3, unit="px", min=0, max=9,
        doc="side of the mean filter applied before thresholding, against sensor noise (0 or 1: off)",
    )
    max_debris_diameter_px: float = param(
        100.0, unit="px", min=0.0, max=100000.0,
        doc="objects whose maximum diameter is below this are debris (Table V: 100 px)",
    )
    min_debris_diameter_um: float = param(
        15.0, unit="µm", min=0.0, max=1000.0,
        doc="specks whose maximum diameter is below this (and below 5 px whatever the pixel size) are noise, "
        "not debris for the clearance rule: a sixth of the grippers' 100 µm tips; 6.7 px at 2X, more than "
        "the 4.2 px a pair of hot pixels spreads to through the 3x3 mean",
    )
    sixteen_bit_depth: int = param(
        0, unit="bit", min=0, max=16,
        doc="significant bits of a 16-bit image (12 for Mono12 aligned low); 0: from the camera's pixel format, "
        "the TIFF metadata, else the values (vision/bit_depth.py)",
    )

    def check(self) -> None:
        if 0 < self.sixteen_bit_depth < 9:
            raise ParameterError(
                f"segmentation.sixteen_bit_depth = {self.sixteen_bit_depth}: give 9..16 bits, or 0 to read it "
                "from the camera, the file or the values"
            )
        if self.t_low >= self.t_high:
            raise ParameterError(
                f"segmentation.t_low ({self.t_low}) must be below segmentation.t_high ({self.t_high})"
            )


@dataclass(frozen=True)
class IlluminationParams:
    """Background and illumination correction before thresholding
    (:mod:`fibrobot_core.vision.illumination`); grey levels on the 8-bit scale."""

    method: str = param(
        "estimate", unit="", choices=("estimate", "flat-field", "none"),
        doc="'estimate': the background estimated from the frame itself (median over background_window_um); "
        "'flat-field': the imaging profile's dark and backlight frames (else the estimate, with a warning); "
        "'none': the frame as it is",
    )
    background_window_um: float = param(
        400.0, unit="µm", min=50.0, max=100000.0,
        doc="side of the median window of the estimate: 8x Table V's widest fiber (50 µm), so a fiber "
        "covers at most ~1/8 of it and the median stays on the background",
    )
    background_level: int = param(
        10, unit="grey (8-bit)", min=0, max=100,
        doc="grey level the corrected background is brought to (the middle of SPEC 8's 6-14), so the "
        "thresholds keep their meaning on clean frames",
    )
    max_background_grey: int = param(
        60, unit="grey (8-bit)", min=1, max=255,
        doc="a frame whose median (its background) is brighter gets a warning: crossed polarizers give a dark "
        "background (SPEC 8: 6-14; an uneven rig's +30 stays below 60)",
    )
    defect_delta: int = param(
        25, unit="grey (8-bit)", min=0, max=255,
        doc="a pixel this far above (hot) or below (dead) all 8 neighbours is a sensor defect and is "
        "repaired (a blurred image has no single-pixel peaks; 0: off)",
    )


@dataclass(frozen=True)
class SkeletonParams:
    """The skeleton (SPEC 3.3, 3.4): the spurs pruned, the maximum fiber width (Table V) and how far apart
    a bond's branch points may lie."""

    max_spur_um: float = param(
        40.0, unit="µm", min=0.0, max=10000.0,
        doc="spurs up to this length are pruned (Np of SPEC 3.3, converted to px)",
    )
    max_fiber_width_um: float = param(50.0, unit="µm", min=1.0, max=1000.0, doc="Table V: maximum fiber width")
    bond_branch_distance_um: float = param(
        100.0, unit="µm", min=0.0, max=10000.0,
        doc="a bond's two branch points lie at most this far apart (SPEC 3.4: 2 x max fiber width)",
    )


@dataclass(frozen=True)
class MeasureParams:
    """How a fiber's length and width are measured (SPEC 3.4;
    :mod:`fibrobot_core.vision.centerline`)."""

    method: str = param(
        "edges", unit="", choices=("edges", "steps"),
        doc="'edges': sub-pixel centerline between the fiber's edges, tip to tip (length includes the rounded "
        "ends), width between the edges; 'steps': the skeleton's pixel steps (1 and sqrt 2) and the distance "
        "transform, as before issue 15",
    )
    station_spacing_um: float = param(
        4.0, unit="µm", min=0.5, max=200.0,
        doc="spacing of the cross-sections along a fiber (about 2 px at 2X zoom: many sections average the "
        "noise, and a chord of 2 px shortens a curve of 70°/mm by under 1e-5)",
    )
    smoothing_um: float = param(
        20.0, unit="µm", min=0.0, max=1000.0,
        doc="moving average of the centerline along the fiber (0: off); shorter than the bends of a curly fiber",
    )
    edge_level: float = param(
        0.5, unit="", min=0.1, max=0.9,
        doc="the edge is where the grey level falls to this share between the background beside the fiber "
        "and its ridge (0.5: the half maximum, the true edge of a blurred fiber wider than the blur)",
    )
