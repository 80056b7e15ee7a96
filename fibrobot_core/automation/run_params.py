"""The one parameter tree a cycle runs with: the analysis's (vision, the grasp
rules of each mode, the 3D reconstruction) and the motion, one TOML file
(``fibrobot params`` prints it; a preset is such a file, :mod:`.presets`).

The station holds one (``Station.vision_params``) and hands it whole to each
cycle; the override checks read their thresholds from the same tree
(:meth:`~fibrobot_core.automation.override.OverrideRules.from_params`)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace

import tomli_w

from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.automation.autofocus import AutofocusParams
from fibrobot_core.automation.motion import MotionParams
from fibrobot_core.automation.touch_down import TouchDownParams
from fibrobot_core.params import params_to_mapping


@dataclass(frozen=True)
class RunParams(VisionParams):
    """Every rule and motion parameter: :class:`VisionParams` plus ``[motion]`` (the cycles'),
    ``[touch_down]`` and ``[autofocus]`` (the heights measured on the rig)."""

    motion: MotionParams = field(default_factory=MotionParams)
    touch_down: TouchDownParams = field(default_factory=TouchDownParams)
    autofocus: AutofocusParams = field(default_factory=AutofocusParams)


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


def params_hash(params) -> str:
    """A short fingerprint of the whole tree (12 hex digits of the SHA-256 of its values, keys sorted):
    each cycle's result carries it, and the run folder holds the tree under it
    (``params/<hash>.toml``); two trees of the same values have the same hash."""
    text = json.dumps(params_to_mapping(as_run_params(params)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def params_toml(params) -> str:
    """The whole tree as TOML (every table and field: the file documents the run by itself)."""
    return tomli_w.dumps(params_to_mapping(as_run_params(params)))
