"""The analysis: image processing, geometry and grasp rules composed into
decisions (SPEC 3, 4, 6).

- :func:`analyze_image` (:mod:`.image`): the 2D analysis of one frame, with
  the wet-fiber grasp decision of every object in wet mode;
- :func:`analyze_pair` (:mod:`.pair`): a stereo pair, objects paired between
  the views, reconstructed in 3D, with the dry-fiber and bond grasp points;
- :mod:`.overlay` draws a result, :mod:`.preview` counts it for the imaging
  setup.

Public API::

    analyze_image(image, *, um_per_px, params=None, mode="wet") -> AnalysisResult
    analyze_pair(images, matrices, *, mode, params=None, calibrations=None, frame="N") -> dict
"""

from fibrobot_core.analysis.image import AnalysisResult, DetectedObject, analyze_image
from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.analysis.params import VisionParams

__all__ = ["AnalysisResult", "DetectedObject", "VisionParams", "analyze_image", "analyze_pair"]
