"""The one parameter tree a cycle runs with: the analysis's (vision, the grasp
rules of each mode, the 3D reconstruction) and the motion, one TOML file
(``fibrobot params`` prints it; a preset is such a file, :mod:`.presets`).

The station holds one (``Station.vision_params``) and hands it whole to each
cycle; the override checks read their thresholds from the same tree
(:meth:`~fibrobot_core.automation.override.OverrideRules.from_params`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.automation.motion import MotionParams


@dataclass(frozen=True)
class RunParams(VisionParams):
    """Every rule and motion parameter: :class:`VisionParams` plus ``[motion]``."""

    motion: MotionParams = field(default_factory=MotionParams)


def as_run_params(params) -> RunParams:
    """``params`` as a whole tree: a RunParams as it is, a VisionParams with the default motion, None the defaults."""
    if params is None:
        return RunParams()
    if isinstance(params, RunParams):
        return params
    if isinstance(params, VisionParams):
        return RunParams(**{name: getattr(params, name) for name in VisionParams.__dataclass_fields__})
    raise TypeError(f"expected RunParams or VisionParams, got {type(params).__name__}")


def with_motion(params, motion: MotionParams) -> RunParams:
    return replace(as_run_params(params), motion=motion)
