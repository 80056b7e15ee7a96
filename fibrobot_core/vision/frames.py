"""Checking and reading camera frames: what the pipeline accepts, and clear
errors for everything else."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import write_bytes_atomically
from fibrobot_core.vision.frame_warnings import FrameWarning
from fibrobot_core.vision.image_header import check_header, check_pixel_limit
from fibrobot_core.vision.limits import MAX_IMAGE_PIXELS

MIN_SIDE_PX = 8
SATURATED_SHARE = 0.5  # a frame with at least this share of pixels at full scale


def as_grey_frame(
    image: np.ndarray, *, name: str = "image", full_scale: int | None = None
) -> tuple[np.ndarray, list[str]]:
    """Return a 2D uint8/uint16 frame ready for analysis, plus warnings.

    Accepts 2D uint8/uint16; 3- or 4-channel arrays (RGB/RGBA, last axis) are
    read as grey when all colour channels are equal and converted to luminance
    (ITU-R 601) with a warning otherwise; a grey + alpha array (last axis 2)
    is read as its grey channel; finite float arrays with values in 0..255 are
    taken as 8-bit grey levels (but floats all within 0..1 look normalised and
    are refused).  ``full_scale`` is the saturation level (default: the
    dtype's maximum; 4095 for 12-bit data in 16-bit pixels).  Raises
    :class:`BadInputError` with a one-line reason for anything else.
    """
    warnings: list[str] = []
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 2:
        a = a[..., 0]  # grey + alpha
    if a.ndim == 3 and a.shape[2] in (3, 4):
        rgb = a[..., :3]
        if np.array_equal(rgb[..., 0], rgb[..., 1]) and np.array_equal(rgb[..., 1], rgb[..., 2]):
            a = rgb[..., 0]
        else:
            warnings.append(FrameWarning("colour-converted", f"{name}: colour image converted to luminance"))
            lum = rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114
            a = np.rint(lum).astype(a.dtype) if a.dtype.kind in "ui" else lum
    if a.ndim != 2:
        raise BadInputError(f"{name}: expected a 2D grey image, got an array of shape {a.shape}")
    if a.shape[0] < MIN_SIDE_PX or a.shape[1] < MIN_SIDE_PX:
        raise BadInputError(
            f"{name}: image is {a.shape[1]}x{a.shape[0]} px; need at least {MIN_SIDE_PX}x{MIN_SIDE_PX}"
        )
    if a.dtype == np.bool_:
        raise BadInputError(f"{name}: got a binary mask; pass the grey camera frame")
    if a.dtype.kind == "f":
        if not np.all(np.isfinite(a)):
            raise BadInputError(f"{name}: image contains NaN or infinite values; check the source")
        lo, hi = float(a.min()), float(a.max())
        if lo < 0 or hi > 255:
            raise BadInputError(
                f"{name}: float image values span {lo:g}..{hi:g}; floats must be 8-bit grey levels "
                "0..255 (save 16-bit data as uint16)"
            )
        if 0 < hi <= 1.0:
            raise BadInputError(
                f"{name}: float image values span {lo:g}..{hi:g}, which looks normalised to 0..1; "
                "save the frame as 8- or 16-bit integers"
            )
        a = np.rint(a).astype(np.uint8)
    elif a.dtype.kind in "ui" and a.dtype not in (np.uint8, np.uint16):
        lo, hi = int(a.min()), int(a.max())
        if lo < 0 or hi > 65535:
            raise BadInputError(f"{name}: {a.dtype} values span {lo}..{hi}; expected 8- or 16-bit grey levels")
        a = a.astype(np.uint16 if hi > 255 else np.uint8)
    elif a.dtype not in (np.uint8, np.uint16):
        raise BadInputError(f"{name}: unsupported pixel type {a.dtype}; expected uint8 or uint16")
    lo, hi = int(a.min()), int(a.max())
    if lo == hi:
        what = "all black" if hi == 0 else f"uniform (every pixel {hi})"
        raise BadInputError(f"{name}: frame is {what}; check the backlight, exposure and camera")
    check_saturation(a, full_scale, name)
    return np.ascontiguousarray(a), warnings


def check_saturation(a: np.ndarray, full_scale: int | None = None, name: str = "image") -> None:
    """Refuse a frame of which half the pixels or more are at ``full_scale``
    (default: the dtype's maximum)."""
    full = np.iinfo(a.dtype).max if full_scale is None else min(int(full_scale), np.iinfo(a.dtype).max)
    if int(a.max()) >= full:
        share = float(np.count_nonzero(a >= full)) / a.size
        if share >= SATURATED_SHARE:
            raise BadInputError(
                f"{name}: {share:.0%} of pixels are saturated; lower the exposure or backlight"
            )


def read_image(path: str | Path, *, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """Read an image file as an array (TIFF via tifffile, others via Pillow).

    Raises :class:`BadInputError` naming the file for a missing, unreadable,
    truncated or empty file, and for one larger than ``max_pixels`` (width x
    height, read from its header before anything is decoded).
    """
    path = Path(path)
    if not path.exists():
        raise BadInputError(f"{path}: no such file")
    if path.is_dir():
        raise BadInputError(f"{path}: is a folder, not an image file")
    if path.stat().st_size == 0:
        raise BadInputError(f"{path}: file is empty")
    if path.suffix.lower() in (".tif", ".tiff"):
        return _read_tiff(path, max_pixels)
    check_header(path, limit=max_pixels)
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            # the pixel limit is ours (checked below, on the size Pillow read from the header);
            # Pillow's own error, at twice its limit, stays a second line
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im_ctx = Image.open(path)
        with im_ctx as im:
            check_pixel_limit(path, *im.size, limit=max_pixels)
            im.load()
            if im.mode == "CMYK":
                im = im.convert("RGB")
            if im.mode in ("I;16", "I;16B", "I;16L"):
                return np.asarray(im, dtype=np.uint16)
            if im.mode == "I":
                return np.asarray(im)
            if im.mode == "P":
                im = im.convert("RGB")
            if im.mode in ("LA",):
                im = im.convert("L")
            return np.asarray(im)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise BadInputError(f"{path}: image is too large to read safely ({_short(exc)})") from exc
    except BadInputError:
        raise
    except UnidentifiedImageError as exc:
        raise BadInputError(f"{path}: not an image file Fibrobot can read (TIFF, PNG, JPEG, BMP)") from exc
    except (OSError, SyntaxError, ValueError) as exc:
        raise BadInputError(f"{path}: cannot read image ({_short(exc)}); the file may be truncated or corrupt") from exc


def _read_tiff(path: Path, max_pixels: int) -> np.ndarray:
    import logging

    import tifffile

    log = logging.getLogger("tifffile")
    previous = log.level
    log.setLevel(logging.CRITICAL)  # its complaints become our one-line error
    try:
        with tifffile.TiffFile(path) as tif:
            if len(tif.pages) == 0:
                raise BadInputError(f"{path}: TIFF holds no image; the file may be truncated or corrupt")
            if len(tif.pages) > 1:
                raise BadInputError(
                    f"{path}: TIFF holds {len(tif.pages)} pages; Fibrobot analyses one frame per file "
                    "(split the stack, e.g. with tifffile)"
                )
            page = tif.pages[0]
            check_pixel_limit(path, page.imagewidth, page.imagelength, limit=max_pixels)
            a = page.asarray()
            if page.planarconfig == tifffile.PLANARCONFIG.SEPARATE and a.ndim == 3:
                a = np.moveaxis(a, 0, -1)  # samples first -> last
            if page.photometric == tifffile.PHOTOMETRIC.MINISWHITE and a.dtype.kind in "ui":
                a = np.iinfo(a.dtype).max - a
    except BadInputError:
        raise
    except Exception as exc:  # tifffile raises many types for corrupt files
        raise BadInputError(f"{path}: cannot read TIFF ({_short(exc)}); the file may be truncated") from exc
    finally:
        log.setLevel(previous)
    if a.size == 0:
        raise BadInputError(f"{path}: TIFF holds no image data; the file may be truncated or corrupt")
    return np.asarray(a)


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def write_png(path: str | Path, image: np.ndarray, *, compression: int = 3) -> Path:
    """Write ``image`` (grey, or BGR as OpenCV draws) as a PNG file, atomically.

    Encoded in memory by OpenCV and written through Python's file API: OpenCV's
    own ``imwrite`` cannot take a file name that is not UTF-8 (it crashes the
    process); Python gives the OS the name's bytes as they are.  Raises
    :class:`OSError` when the file cannot be written."""
    import cv2

    ok, encoded = cv2.imencode(".png", np.ascontiguousarray(image), [cv2.IMWRITE_PNG_COMPRESSION, compression])
    if not ok:
        raise OSError(f"cannot encode {path} as PNG")
    return write_bytes_atomically(path, encoded.tobytes())
