"""The views a procedure decides on: each exposed after the last move settled, the views of a stereo
pair within a tolerance of each other.

:func:`settled_views` triggers every software-triggered camera first (both exposures start together),
then takes from each camera the first frame exposed at or after ``since_s``
(:meth:`~fibrobot_core.hardware.cameras.Camera.grab_after`: older ones are discarded and counted
stale).  Free-running cameras are not synchronised: when the exposure starts of the views are further
apart than ``pair_tolerance_ms``, the views that are behind are retaken (their next frames exposed
after the newest view, less the tolerance), ``retakes`` times, then the pair is refused
(:class:`OutOfSync`), never analysed as if it were one instant.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from fibrobot_core.errors import DeviceError
from fibrobot_core.hardware.cameras import Camera, Frame
from fibrobot_core.params import param


class OutOfSync(DeviceError):
    """The views of a stereo pair were exposed too far apart, also when retaken."""


@dataclass(frozen=True)
class SyncParams:
    pair_tolerance_ms: float = param(50.0, unit="ms", min=0.1, max=1000.0,
                                     doc="the most the exposure starts of a stereo pair's views may differ")
    retakes: int = param(1, unit="", min=0, max=5, doc="times a pair out of sync is retaken before it is refused")


DEFAULT_SYNC = SyncParams()


def spread_s(frames: Sequence[Frame]) -> float:
    starts = [f.exposure_start_s for f in frames]
    return max(starts) - min(starts)


def settled_views(cameras: Sequence[Camera], since_s: float, *, params: SyncParams = DEFAULT_SYNC,
                  timeout_s: float = 2.0) -> list[Frame]:
    """One frame of each camera, each exposed at or after ``since_s`` (the rig's clock), all within
    ``params.pair_tolerance_ms`` of each other; :class:`OutOfSync` when they cannot be."""
    tolerance = params.pair_tolerance_ms / 1000.0
    for cam in cameras:
        cam.trigger()  # the triggered ones expose now, together
    frames = [cam.grab_after(since_s, timeout_s) for cam in cameras]
    for _ in range(params.retakes):
        if len(frames) < 2 or spread_s(frames) <= tolerance:
            return frames
        newest = max(f.exposure_start_s for f in frames)
        behind = [k for k, f in enumerate(frames) if f.exposure_start_s < newest - tolerance]
        for k in behind:
            cameras[k].trigger()
        for k in behind:
            frames[k] = cameras[k].grab_after(max(since_s, newest - tolerance), timeout_s, count_stale=False)
    if len(frames) >= 2 and spread_s(frames) > tolerance:
        names = ", ".join(c.name for c in cameras)
        raise OutOfSync(f"{names}: the two views were exposed {spread_s(frames) * 1000:.0f} ms apart, also when "
                        f"retaken (at most {params.pair_tolerance_ms:g} ms): their frames are not one instant; "
                        "trigger the cameras together (software trigger) or check their frame rates")
    return frames
