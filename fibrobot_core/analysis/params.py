"""The parameters of the analysis of a frame or a stereo pair: illumination,
segmentation, skeleton and measures (vision, tuned per zoom level: SPEC 3),
the grasp rules of each mode (wet fibers, dry fibers, bonds) and the 3D
reconstruction, one TOML table each (``fibrobot params`` prints them, with
the motion that the automation adds: :class:`~fibrobot_core.automation.run_params.RunParams`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.grasp.params import DryGraspParams, WetGraspParams
from fibrobot_core.stereo.params import StereoParams
from fibrobot_core.vision.params import IlluminationParams, MeasureParams, SegmentationParams, SkeletonParams

#: the tables an imaging profile holds for its zoom level (the thesis tuned them per zoom: SPEC 3);
#: the rules are the fibers' and the grippers', not the optics', and stay as they are when the zoom changes
PER_ZOOM = ("illumination", "segmentation", "skeleton", "measure")


@dataclass(frozen=True)
class VisionParams:
    """All parameters of :func:`fibrobot_core.analysis.analyze_image` and
    :func:`fibrobot_core.analysis.analyze_pair`."""

    illumination: IlluminationParams = field(default_factory=IlluminationParams)
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    skeleton: SkeletonParams = field(default_factory=SkeletonParams)
    measure: MeasureParams = field(default_factory=MeasureParams)
    grasp_wet: WetGraspParams = field(default_factory=WetGraspParams)
    grasp_dry: DryGraspParams = field(default_factory=DryGraspParams)
    grasp_bond: BondGraspParams = field(default_factory=BondGraspParams)
    stereo: StereoParams = field(default_factory=StereoParams)

    def with_imaging(self, imaging: VisionParams):
        """These parameters with an imaging profile's per-zoom tables (:data:`PER_ZOOM`) in place of their own."""
        return replace(self, **{name: getattr(imaging, name) for name in PER_ZOOM})
