"""2D fiber vision: segmentation, Guo-Hall thinning, pruning, skeleton analysis.

Public API::

    thin(mask) -> bool ndarray
    prune(skeleton, max_spur_px) -> bool ndarray
    analyze_image(image, *, um_per_px, params=None) -> AnalysisResult
"""

from fibrobot_core.vision.params import SegmentationParams, SkeletonParams, VisionParams
from fibrobot_core.vision.pipeline import AnalysisResult, DetectedObject, analyze_image
from fibrobot_core.vision.pruning import end_and_branch_points, prune
from fibrobot_core.vision.thinning import thin

__all__ = [
    "AnalysisResult",
    "DetectedObject",
    "SegmentationParams",
    "SkeletonParams",
    "VisionParams",
    "analyze_image",
    "end_and_branch_points",
    "prune",
    "thin",
]
