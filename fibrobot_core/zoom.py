"""One zoom rule for every front end: when two zoom readings are the same zoom level."""

from __future__ import annotations

DEFAULT_ZOOM = 2.0  # the cycles', the simulated rig's start and every command's default zoom
ZOOM_TOLERANCE = 0.0025  # relative: the Navitar's steps repeat far better than this; 2.00 vs 2.005 is the same


def same_zoom(a: float, b: float) -> bool:
    """``a`` and ``b`` (magnifications, X) are the same zoom level."""
    return abs(float(a) - float(b)) <= ZOOM_TOLERANCE * max(abs(float(a)), abs(float(b)))
