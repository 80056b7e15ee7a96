"""Background and illumination correction before thresholding (issue 15).

The analysis thresholds a polarized-backlight frame: bright fibers on a dark
background (the polarizers crossed).  A real rig's frame is not that ideal:
the light leaking through the crossed polarizers is uneven (offsets of tens
of grey levels across the frame), the optics vignette (the corners at 60 %
of the centre's brightness), the sensor has a dark offset and hot and dead
pixels.  The model of a raw frame ``I`` used here::

    I(x) = D(x) + V(x) * (b + s(x))

``D`` is the sensor's dark frame (backlight off: offset and hot pixels), ``V``
the illumination and vignetting, ``b`` the share of light that leaks through
the crossed polarizers where there is no sample, and ``s`` the sample's
(the fibers') signal.  A backlight frame ``F`` taken without a sample is
``D + V*b``, so ``F - D`` measures the illumination (``V`` up to the
constant ``b``) and :meth:`FlatField.correct` returns::

    (I - F) * g_ref / smooth(F - D)

the fibers' signal on a zero background, each pixel's gain brought to that
of the frame's brightest part (``g_ref``, the 99th percentile of the
smoothed ``F - D``), so a fiber in a vignetted corner keeps the brightness it
has in the centre.  When ``F - D`` is too weak to measure the illumination
(below :data:`MIN_GAIN_GREY` grey levels on the 8-bit scale: a perfect
extinction), the correction subtracts the backlight frame only.

Without a flat field the analysis estimates the background from the frame
itself (:func:`estimate_background`): the median over a window much larger
than the widest fiber, which follows slow variations and ignores fibers (a
fiber covers a small share of the window).

Which correction runs is ``VisionParams.illumination.method``
(:class:`IlluminationParams`): "estimate" (default), "flat-field" (the
imaging profile's dark and backlight frames, passed to
:func:`~fibrobot_core.analysis.analyze_image` as ``flat_field=``) or "none".
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from fibrobot_core.vision.frame_warnings import FrameWarning
from fibrobot_core.vision.params import IlluminationParams

MIN_GAIN_GREY = 2.0  # 8-bit grey levels: F - D below this does not measure the illumination
MIN_GAIN_SHARE = 0.2  # the gain is never raised more than 1 / this (5x), against noise where V is ~0
GAIN_SMOOTH_PX = 31  # side of the box filter that smooths F - D (the illumination varies slowly)
DEFECT_SIGMAS = 8.0  # a defect departs from its neighbourhood by this many robust sigmas ...
DEFECT_MIN_GREY = 12.0  # ... and by at least this many 8-bit grey levels


def _full_scale(a: np.ndarray) -> float:
    return float(np.iinfo(a.dtype).max) if a.dtype.kind in "ui" else 255.0


@dataclass(frozen=True, eq=False)
class FlatField:
    """The imaging profile's dark frame (backlight off) and backlight frame
    (backlight on, no sample), each of the camera's frame shape and dtype.

    The offset and gain are computed once, at the first correction.
    ``correct(image)`` gives the fibers' signal on a zero background with the
    illumination made even (float32, on the image's grey scale: 0..255 for
    8-bit, 0..65535 for 16-bit); ``defect_map()`` the hot and dead pixels.
    """

    dark: np.ndarray
    backlight: np.ndarray

    def __post_init__(self) -> None:
        dark, backlight = np.asarray(self.dark), np.asarray(self.backlight)
        if dark.ndim != 2 or dark.shape != backlight.shape:
            raise ValueError(
                f"flat field: the dark {dark.shape} and backlight {backlight.shape} frames must be 2D, one shape"
            )
        object.__setattr__(self, "dark", dark)
        object.__setattr__(self, "backlight", backlight)

    @property
    def shape(self) -> tuple[int, int]:
        return self.dark.shape

    @cached_property
    def _gain(self) -> tuple[np.ndarray, np.ndarray | None]:
        """(offset, gain or None): the frame to subtract and the per-pixel
        factor that evens the illumination (None: not measurable)."""
        dark = self.dark.astype(np.float32)
        lit = self.backlight.astype(np.float32) - dark
        # the illumination is slow: a 5x5 median drops defects, the box filter the noise
        smooth_lit = cv2.blur(cv2.medianBlur(lit, 5), (GAIN_SMOOTH_PX, GAIN_SMOOTH_PX))
        offset = dark + smooth_lit
        ref = float(np.percentile(smooth_lit, 99))
        if ref < MIN_GAIN_GREY * _full_scale(self.dark) / 255.0:
            return offset, None
        gain = ref / np.maximum(smooth_lit, MIN_GAIN_SHARE * ref)
        return offset, gain.astype(np.float32)

    def correct(self, image: np.ndarray) -> np.ndarray:
        """The corrected frame (float32, on ``image``'s grey scale; the
        background at 0, noise around it may be negative)."""
        image = np.asarray(image)
        if image.shape != self.shape:
            raise ValueError(
                f"flat field: the frame is {image.shape[1]}x{image.shape[0]} px, the flat field "
                f"{self.shape[1]}x{self.shape[0]} px; capture the flat field again for this camera"
            )
        offset, gain = self._gain
        out = image.astype(np.float32) - offset
        if gain is not None:
            out *= gain
        return out

    def defect_map(self) -> np.ndarray:
        """Hot pixels (bright in the dark frame) and dead pixels (dark in the
        backlight frame, where the illumination says they should not be),
        each against its 5x5 neighbourhood (bool, the frame's shape)."""
        return self._defects.copy()

    @cached_property
    def _defects(self) -> np.ndarray:
        scale = _full_scale(self.dark) / 255.0
        hot = _outliers(self.dark.astype(np.float32), scale) > 0
        dead = _outliers(self.backlight.astype(np.float32), scale) < 0
        return hot | dead


def _outliers(frame: np.ndarray, scale: float) -> np.ndarray:
    """Signed residual of ``frame`` to its 5x5 median where it departs by
    more than the defect limits, else 0."""
    residual = frame - cv2.medianBlur(frame, 5)
    mad = float(np.median(np.abs(residual)))
    limit = max(DEFECT_SIGMAS * 1.4826 * mad, DEFECT_MIN_GREY * scale)
    return np.where(np.abs(residual) > limit, residual, 0.0)


ESTIMATE_WINDOW_COARSE_PX = 15  # the estimate's median runs over this many coarse pixels a side


def estimate_background(frame: np.ndarray, window_px: float, scale: float = 1.0) -> np.ndarray:
    """The frame's background (uint8 on the 8-bit grey scale, ``frame``'s
    shape), following variations slower than ``window_px``.

    The frame is averaged down to coarse pixels of ``window_px / 15`` (the
    mean also cuts the noise), the median is taken over 15 x 15 coarse pixels
    (a fiber covers a small share of the window, so the median is the
    background's), and the result is interpolated back to full size.  The
    median runs on 8-bit grey levels (``frame / scale``): its values are
    whole 8-bit grey levels, smoothed by the interpolation.
    """
    h, w = frame.shape
    factor = max(1, int(round(window_px / ESTIMATE_WINDOW_COARSE_PX)))
    ch, cw = max(1, h // factor), max(1, w // factor)
    # a whole factor (the remainder's rows and columns left out) takes OpenCV's fast path
    whole = frame[:ch * factor, :cw * factor] if h >= factor and w >= factor else frame
    coarse = cv2.resize(whole, (cw, ch), interpolation=cv2.INTER_AREA)
    if coarse.dtype != np.uint8:
        coarse = np.clip(np.rint(coarse.astype(np.float32) / scale), 0, 255).astype(np.uint8)
    k = min(ESTIMATE_WINDOW_COARSE_PX, 2 * ((min(ch, cw) - 1) // 2) + 1)
    if k >= 3:
        coarse = cv2.medianBlur(coarse, k)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_LINEAR)


def _level_shift(frame: np.ndarray, background: np.ndarray, level: int) -> np.ndarray:
    """``frame - background + level`` in ``frame``'s dtype, with ``background``
    on ``frame``'s scale and dtype.  Raised where the background is below
    ``level`` and lowered where above, so each pixel saturates only where the
    true result would leave the dtype's range."""
    lvl = np.full_like(background, level)
    up = cv2.subtract(lvl, background)
    down = cv2.subtract(background, lvl)
    return cv2.subtract(cv2.add(frame, up), down)


def subtract_background(frame: np.ndarray, background: np.ndarray, level_grey: float, scale: float) -> np.ndarray:
    """The frame with its ``background`` (:func:`estimate_background`, 8-bit
    grey) replaced by ``level_grey`` (8-bit grey), in ``frame``'s dtype."""
    level = int(round(level_grey * scale))
    if frame.dtype != np.uint8:
        background = np.rint(background.astype(np.float32) * scale).astype(frame.dtype)
    return _level_shift(frame, background, level)


def apply_flat_field(frame: np.ndarray, flat_field: FlatField, level_grey: float, scale: float) -> np.ndarray:
    """:meth:`FlatField.correct` with the background brought to ``level_grey``
    (8-bit grey), in ``frame``'s dtype (clipped to its range)."""
    out = flat_field.correct(frame)
    out += level_grey * scale
    top = np.iinfo(frame.dtype).max
    np.clip(out, 0, top, out=out)
    return np.rint(out, out=out).astype(frame.dtype)


def correct_illumination(
    frame: np.ndarray,
    params: IlluminationParams,
    *,
    um_per_px: float,
    scale: float,
    flat_field: FlatField | None = None,
    name: str = "image",
    background: np.ndarray | None = None,
) -> tuple[np.ndarray, list[FrameWarning]]:
    """The frame after ``params.method``'s correction (same dtype), and the
    warnings it gave.  ``scale`` is the factor from 8-bit grey levels to the
    frame's (1 for 8-bit frames); ``background``: the frame's
    :func:`estimate_background` when already computed."""
    warnings: list[FrameWarning] = []
    if params.method == "none":
        return frame, warnings
    if params.method == "flat-field":
        if flat_field is None:
            warnings.append(FrameWarning(
                "no-flat-field",
                f"{name}: illumination.method is 'flat-field' but no flat field was given; the background "
                "was estimated from the frame (capture the dark and backlight frames in the imaging wizard)",
            ))
        elif flat_field.shape != frame.shape:
            warnings.append(FrameWarning(
                "flat-field-shape",
                f"{name}: the flat field is {flat_field.shape[1]}x{flat_field.shape[0]} px, the frame "
                f"{frame.shape[1]}x{frame.shape[0]} px; the background was estimated from the frame "
                "(capture the flat field again for this camera)",
            ))
        else:
            return apply_flat_field(frame, flat_field, params.background_level, scale), warnings
    if background is None:
        background = estimate_background(frame, params.background_window_um / um_per_px, scale)
    return subtract_background(frame, background, params.background_level, scale), warnings
