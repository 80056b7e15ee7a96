"""2D fiber vision: segmentation, Guo-Hall thinning, pruning, skeleton analysis
(pure image processing; the analysis of a frame with its grasp decisions is
:func:`fibrobot_core.analysis.analyze_image`).

Public API::

    thin(mask) -> bool ndarray
    prune(skeleton, max_spur_px) -> bool ndarray
    end_and_branch_points(skeleton) -> (ends (K, 2), branches (B, 2))
    shortest_path(skeleton, start_rc, goal_rc) -> ((K, 2) path, length_px)
"""

from fibrobot_core.vision.params import SegmentationParams, SkeletonParams
from fibrobot_core.vision.pruning import end_and_branch_points, prune
from fibrobot_core.vision.skeleton import shortest_path
from fibrobot_core.vision.thinning import thin

__all__ = [
    "SegmentationParams",
    "SkeletonParams",
    "end_and_branch_points",
    "prune",
    "shortest_path",
    "thin",
]
