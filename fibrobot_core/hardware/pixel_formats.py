"""The cameras' pixel formats (GenICam PFNC names) and the unpacking of packed ones.

Mono8 is one byte per pixel; Mono12 and Mono16 two (little-endian, Mono12's
data aligned low: 0..4095); **Mono12p** packs two 12-bit pixels into three
bytes, low bits first (PFNC): pixel 0 = byte 0 | (byte 1 & 0x0F) << 8,
pixel 1 = byte 1 >> 4 | byte 2 << 4.  harvesters expands the packed formats
it knows itself; the driver unpacks raw packed data it is handed
(:func:`image_of_buffer`), so a frame is always uint8 (Mono8) or uint16.
"""

from __future__ import annotations

import numpy as np

from fibrobot_core.errors import DeviceError

PACKED_12 = ("Mono12p",)


def packed_size(width: int, height: int) -> int:
    return (width * height * 3 + 1) // 2


def unpack_mono12p(raw: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) uint16 from Mono12p bytes."""
    raw = np.asarray(raw, dtype=np.uint8).ravel()
    n = width * height
    if raw.size != packed_size(width, height):
        raise DeviceError(f"a Mono12p frame of {raw.size} bytes, expected {packed_size(width, height)} for "
                          f"{width} x {height} pixels")
    padded = np.concatenate([raw, np.zeros((-raw.size) % 3, np.uint8)]).reshape(-1, 3).astype(np.uint16)
    out = np.empty(padded.shape[0] * 2, dtype=np.uint16)
    out[0::2] = padded[:, 0] | ((padded[:, 1] & 0x0F) << 8)
    out[1::2] = (padded[:, 1] >> 4) | (padded[:, 2] << 4)
    return out[:n].reshape(height, width)


def pack_mono12p(image: np.ndarray) -> np.ndarray:
    """Mono12p bytes of a 12-bit image (what a camera sends; the simulated camera's side)."""
    flat = np.asarray(image, dtype=np.uint16).ravel() & 0x0FFF
    if flat.size % 2:
        flat = np.concatenate([flat, np.zeros(1, np.uint16)])
    a, b = flat[0::2], flat[1::2]
    out = np.empty(a.size * 3, dtype=np.uint8)
    out[0::3] = a & 0xFF
    out[1::3] = (a >> 8) | ((b & 0x0F) << 4)
    out[2::3] = b >> 4
    return out[:packed_size(image.shape[1], image.shape[0])]


def image_of_buffer(data: np.ndarray, width: int, height: int, pixel_format: str) -> np.ndarray:
    """A frame (height, width) from a buffer's data as harvesters hands it: expanded already (uint16 or
    uint8 of width x height values), or the raw bytes of a packed format, unpacked here."""
    data = np.asarray(data)
    if pixel_format in PACKED_12 and data.dtype == np.uint8 and data.size != width * height:
        return unpack_mono12p(data, width, height)
    if pixel_format != "Mono8" and data.dtype == np.uint8 and data.size == 2 * width * height:
        data = data.view("<u2")  # 16-bit pixels handed as their bytes
    if data.size != width * height:
        raise DeviceError(f"a {pixel_format} frame of {data.size} values, expected {width} x {height}")
    return data.reshape(height, width).copy()
