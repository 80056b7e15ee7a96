"""The parameters of the 2D analysis of a frame (:func:`~fibrobot_core.analysis.analyze_image`):
illumination, segmentation, skeleton and measures (vision) and the wet-fiber grasp rules, one TOML
table each (``fibrobot params`` prints them)."""

from __future__ import annotations

from dataclasses import dataclass, field

from fibrobot_core.grasp.params import WetGraspParams
from fibrobot_core.vision.params import IlluminationParams, MeasureParams, SegmentationParams, SkeletonParams


@dataclass(frozen=True)
class VisionParams:
    """All parameters of :func:`fibrobot_core.analysis.analyze_image`."""

    illumination: IlluminationParams = field(default_factory=IlluminationParams)
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    skeleton: SkeletonParams = field(default_factory=SkeletonParams)
    measure: MeasureParams = field(default_factory=MeasureParams)
    grasp_wet: WetGraspParams = field(default_factory=WetGraspParams)
