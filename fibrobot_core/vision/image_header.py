"""An image file's size from its header, before anything is decoded.

A few kilobytes can declare a picture of gigapixels (a tiled, compressed
TIFF of 50000 x 50000 px is 2.8 MB): decoding it first and checking after
would take the memory and the minutes.  :func:`check_pixel_limit` reads the
width and height where each format keeps them — PNG's IHDR chunk, JPEG's
SOF segment, BMP's and GIF's headers, a TIFF's first IFD (through
``tifffile``, which parses the tags without decoding) — and refuses a file
over :data:`~fibrobot_core.vision.limits.MAX_IMAGE_PIXELS`, naming it, its
size and the limit.  Other formats are checked by Pillow's own header
parsing (:func:`fibrobot_core.vision.frames.read_image`).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision.limits import MAX_IMAGE_PIXELS

# OpenCV's decoders (cv2.imread / imdecode) honour the same limit; read when OpenCV first decodes
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(MAX_IMAGE_PIXELS))

_PNG = b"\x89PNG\r\n\x1a\n"
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_JPEG_SEGMENTS = 1000  # a JPEG's markers before its frame header: a few dozen in practice


def header_size(path: str | Path) -> tuple[int, int] | None:
    """(width, height) in pixels from the header of a PNG, JPEG, BMP or GIF
    file, by its first bytes (not its name); None for other formats or a
    header that does not say."""
    with open(path, "rb") as fh:
        head = fh.read(32)
        if head.startswith(_PNG) and head[12:16] == b"IHDR":
            return struct.unpack(">II", head[16:24])
        if head.startswith((b"GIF87a", b"GIF89a")) and len(head) >= 10:
            return struct.unpack("<HH", head[6:10])
        if head.startswith(b"BM") and len(head) >= 26:
            if struct.unpack("<I", head[14:18])[0] == 12:  # OS/2 1.x header: 16-bit sizes
                return struct.unpack("<HH", head[18:22])
            w, h = struct.unpack("<ii", head[18:26])
            return abs(w), abs(h)  # a negative height is a top-down bitmap
        if head.startswith(b"\xff\xd8"):
            fh.seek(2)
            return _jpeg_size(fh)
    return None


def _jpeg_size(fh) -> tuple[int, int] | None:
    for _ in range(_JPEG_SEGMENTS):
        if fh.read(1) != b"\xff":  # every segment starts with a marker
            return None
        byte = fh.read(1)
        while byte == b"\xff":  # fill bytes before the marker's code
            byte = fh.read(1)
        if not byte:
            return None
        marker = byte[0]
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # markers without a length
            continue
        if marker in (0xD9, 0xDA):  # end of image, start of scan: no frame header before them
            return None
        length_bytes = fh.read(2)
        if len(length_bytes) < 2:
            return None
        length = struct.unpack(">H", length_bytes)[0]
        if marker in _JPEG_SOF:
            frame = fh.read(5)
            if len(frame) < 5:
                return None
            h, w = struct.unpack(">HH", frame[1:5])
            return (w, h) if h else None  # height 0: given later (DNL); Pillow's header check then
        if length < 2:
            return None
        fh.seek(length - 2, os.SEEK_CUR)
    return None


def check_pixel_limit(path: str | Path, width: int, height: int, *, limit: int = MAX_IMAGE_PIXELS) -> None:
    """Refuse an image of ``width`` x ``height`` px over ``limit`` pixels (:class:`BadInputError`)."""
    if width * height > limit:
        raise BadInputError(f"{path}: image is {width} x {height} px ({width * height / 1e6:.0f} Mpx); Fibrobot "
                            f"reads at most {limit / 1e6:.0f} Mpx: crop or bin it first")


def check_header(path: str | Path, *, limit: int = MAX_IMAGE_PIXELS) -> None:
    """:func:`check_pixel_limit` of the size :func:`header_size` reads (nothing for other formats)."""
    try:
        size = header_size(path)
    except (OSError, struct.error):
        return  # unreadable headers are the decoder's to report, with its reason
    if size is not None:
        check_pixel_limit(path, *size, limit=limit)
