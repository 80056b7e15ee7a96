"""How many bits of a 16-bit frame carry the signal (issue 15).

A 12-bit sensor (Mono12, Mono12p) delivers its data in 16-bit pixels, either
as they are (aligned low: 0..4095) or shifted up by 4 bits (aligned high:
multiples of 16 up to 65520).  The thresholds are on the 8-bit grey scale
and are scaled to the frame's full scale, so the analysis must know it:

1. ``segmentation.sixteen_bit_depth`` set (9..16, e.g. in ``--params``)
   forces it;
2. else what the source says: the camera's pixel format for live frames
   (:func:`bits_of_pixel_format`), a TIFF file's metadata
   (:func:`tiff_significant_bits`);
3. else the values: all multiples of 16 -> 12-bit aligned high (read on the
   16-bit scale), none above 4095 -> 12-bit aligned low; each with a
   warning saying so.  Otherwise 16 bits.

8-bit frames have 8 bits.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision.frame_warnings import FrameWarning

PIXEL_FORMAT_BITS = {
    "Mono8": 8, "Mono10": 10, "Mono10p": 10, "Mono12": 12, "Mono12p": 12, "Mono12Packed": 12,
    "Mono14": 14, "Mono16": 16,
}
AUTO = 0  # sixteen_bit_depth's "not forced"


def bits_of_pixel_format(pixel_format: str) -> int:
    """Significant bits of a GenICam pixel format (Mono8, Mono12, Mono12p, Mono16, ...)."""
    try:
        return PIXEL_FORMAT_BITS[pixel_format]
    except KeyError:
        known = ", ".join(PIXEL_FORMAT_BITS)
        raise BadInputError(f"pixel format {pixel_format!r} is not a monochrome format Fibrobot knows ({known})") \
            from None


def significant_bits(
    frame: np.ndarray, *, forced: int = AUTO, known: int | None = None, name: str = "image"
) -> tuple[int, list[FrameWarning]]:
    """The bits of ``frame``'s grey scale (its full scale is ``2**bits - 1``)
    and the warnings of the choice.  12-bit data aligned high counts as 16
    bits: its full scale is the 16-bit one."""
    if frame.dtype == np.uint8:
        return 8, []
    if forced != AUTO:
        return int(forced), []
    hi = int(frame.max())
    if known is not None:
        if known >= 16 or hi <= 2**known - 1:
            return int(known), []
        if _multiples_of_16(frame) and known == 12:
            return 16, [FrameWarning(
                "bit-depth-12-high", f"{name}: 12-bit data aligned high (every value a multiple of 16): read "
                "on the 16-bit scale")]
        return 16, [FrameWarning(
            "bit-depth-metadata", f"{name}: the source says {known} significant bits but values reach {hi}; "
            "read as 16-bit (set segmentation.sixteen_bit_depth in --params to force a depth)")]
    if hi > 0 and _multiples_of_16(frame):
        return 16, [FrameWarning(
            "bit-depth-12-high", f"{name}: every value is a multiple of 16: read as 12-bit data aligned high, on "
            "the 16-bit scale (set segmentation.sixteen_bit_depth in --params to force a depth)")]
    if hi <= 4095:
        return 12, [FrameWarning(
            "bit-depth-12-low", f"{name}: no value above 4095 (largest {hi}): read as 12-bit data aligned low "
            "(set segmentation.sixteen_bit_depth = 16 in --params if the frame is 16-bit)")]
    return 16, []


def _multiples_of_16(frame: np.ndarray) -> bool:
    return not np.bitwise_or.reduce(frame & np.uint16(15), axis=None)


def file_significant_bits(path: str | Path) -> int | None:
    """What an image file's metadata says of its depth (TIFF only; None: nothing)."""
    if Path(path).suffix.lower() in (".tif", ".tiff"):
        return tiff_significant_bits(path)
    return None


def tiff_significant_bits(path: str | Path) -> int | None:
    """The significant bits a TIFF file's metadata gives for its 16-bit
    samples, else None: OME-XML's ``SignificantBits``, Micro-Manager's
    ``BitDepth``, the MaxSampleValue tag (below 65535).  Reads tags only."""
    import logging
    import re

    import tifffile

    log = logging.getLogger("tifffile")
    previous = log.level
    log.setLevel(logging.CRITICAL)
    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            if page.bitspersample != 16:
                return None
            ome = tif.ome_metadata
            if ome and (m := re.search(r'SignificantBits="(\d+)"', ome)):
                return _bits_or_none(int(m.group(1)))
            mm = tif.micromanager_metadata
            if mm:
                depth = (mm.get("Summary") or {}).get("BitDepth") if isinstance(mm, dict) else None
                if depth is not None:
                    return _bits_or_none(int(depth))
            tag = page.tags.get("MaxSampleValue")
            if tag is not None:
                value = int(np.max(tag.value))
                if 0 < value < 65535:
                    return _bits_or_none(math.ceil(math.log2(value + 1)))
    except Exception:  # noqa: BLE001 - unreadable metadata: the values decide (the reader reports bad files)
        return None
    finally:
        log.setLevel(previous)
    return None


def _bits_or_none(bits: int) -> int | None:
    return bits if 9 <= bits <= 16 else None
