"""One zoom rule for every front end: the default zoom, and when two zoom readings are the same level."""

from __future__ import annotations

DEFAULT_ZOOM = 2.0  # the cycles', the simulated rig's start and every command's default zoom (X)

#: relative: two zoom factors (X) within this fraction of each other are the same zoom level
#: (the pixel size scales with the zoom; the Navitar's steps repeat far better than this)
ZOOM_TOLERANCE = 0.005


def same_zoom(a: float, b: float) -> bool:
    """Whether two zoom factors are the same zoom level (within :data:`ZOOM_TOLERANCE`, relative):
    the one rule for profiles, calibrations, the optics' reading and the cycles' refusal.

    >>> same_zoom(2.0, 2.009), same_zoom(2.0, 2.02), same_zoom(0.58, 0.5825)
    (True, False, True)
    """
    return abs(float(a) - float(b)) <= ZOOM_TOLERANCE * max(abs(float(a)), abs(float(b)))
