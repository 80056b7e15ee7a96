"""Does a frame look like what the analysis expects — bright fibers on the
even, dark background of a polarized backlight seen through crossed
polarizers?  If not, a warning says what is wrong (issue 15).

Judged on every 8th pixel of the frame (after the defects' repair, before
the illumination correction), in 8-bit grey levels:

- ``background-not-dark``: the median (the background: fibers cover a few
  per cent of a frame) is above ``illumination.max_background_grey``;
- ``inverted``: besides, more of the frame lies well below its local
  background than above it: dark objects on a bright background (a negative,
  a bright-field image, polarizers parallel);
- ``not-sparse``: more than :data:`MAX_STRUCTURED_SHARE` of the frame
  departs from its local background (the illumination's estimate) by more
  than :data:`DEPARTURE_GREY`: a textured scene (a photograph), not fibers on
  an even backlight.
"""

from __future__ import annotations

import numpy as np

from fibrobot_core.vision.frame_warnings import FrameWarning
from fibrobot_core.vision.params import IlluminationParams

STEP = 8
DEPARTURE_GREY = 20.0  # 8-bit grey: T_low of Table V's segmentation, what the analysis calls an object
MAX_STRUCTURED_SHARE = 0.3  # dense fiber frames cover ~5-15 %
MIN_DARK_SHARE = 0.005


def check_backlit_frame(
    frame: np.ndarray, background: np.ndarray, params: IlluminationParams, *, scale: float, name: str = "image"
) -> list[FrameWarning]:
    """Warnings for a frame that is not a polarized-backlight fiber frame;
    ``background`` is its :func:`~fibrobot_core.vision.illumination.estimate_background`."""
    grey = frame[::STEP, ::STEP].astype(np.float32)
    if scale != 1.0:
        grey /= scale
    departure = grey - background[::STEP, ::STEP]
    bright = float(np.count_nonzero(departure > DEPARTURE_GREY)) / departure.size
    dark = float(np.count_nonzero(departure < -DEPARTURE_GREY)) / departure.size
    median = float(np.median(grey))
    out: list[FrameWarning] = []
    expects = "the analysis expects bright fibers on a dark background (a polarized backlight, crossed polarizers)"
    if median > params.max_background_grey:
        out.append(FrameWarning(
            "background-not-dark",
            f"{name}: the background is not dark (median grey {median:.0f} of 255, above "
            f"illumination.max_background_grey {params.max_background_grey}); {expects}",
        ))
        if dark >= MIN_DARK_SHARE and dark > bright:
            out.append(FrameWarning(
                "inverted",
                f"{name}: dark objects on a bright background ({100 * dark:.1f}% of the frame well below its "
                "background): the frame looks inverted or bright-field; invert it, or cross the polarizers",
            ))
    if bright + dark > MAX_STRUCTURED_SHARE:
        out.append(FrameWarning(
            "not-sparse",
            f"{name}: {100 * (bright + dark):.0f}% of the frame departs from its local background by more than "
            f"{DEPARTURE_GREY:.0f} grey: a textured scene (a photograph?), not fibers on an even backlight",
        ))
    return out
