"""The pixel limit of every image format, checked in the header before anything is decoded.

The files here declare 50000 x 50000 px (2.5 Gpx) in a few kilobytes or megabytes; a test
fails if any decoder is asked to decode them (its decode function is replaced by one
that raises), so "refused before decoding" is checked without timing anything."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
import tifffile
from PIL import Image, ImageFile

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision.frames import read_image
from fibrobot_core.vision.image_header import header_size
from fibrobot_core.vision.limits import MAX_IMAGE_PIXELS

HUGE = 50_000


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def huge_png(path, w=HUGE, h=HUGE):
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(bytes(4096)))
                     + _chunk(b"IEND", b""))


def huge_jpeg(path, w=HUGE, h=HUGE):
    app0 = b"\xff\xe0" + struct.pack(">H", 16) + b"JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00"
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, h, w, 1) + b"\x01\x11\x00"
    path.write_bytes(b"\xff\xd8" + app0 + sof + b"\xff\xda" + struct.pack(">H", 8) + b"\x01\x01\x00\x00\x3f\x00"
                     + bytes(64) + b"\xff\xd9")


def huge_bmp(path, w=HUGE, h=HUGE):
    info = struct.pack("<IiiHHIIiiII", 40, w, -h, 1, 8, 0, 0, 2835, 2835, 256, 0)
    palette = b"".join(bytes((i, i, i, 0)) for i in range(256))
    offset = 14 + len(info) + len(palette)
    path.write_bytes(b"BM" + struct.pack("<IHHI", offset + 64, 0, 0, offset) + info + palette + bytes(64))


def huge_gif(path, w=HUGE, h=HUGE):
    path.write_bytes(b"GIF89a" + struct.pack("<HHBBB", w, h, 0, 0, 0) + b"\x2c" + struct.pack("<HHHHB", 0, 0, w, h, 0)
                     + b"\x02\x02\x44\x01\x00\x3b")


def huge_tiled_tiff(path, w=HUGE, h=HUGE, tile=512):
    """A tiled, deflate-compressed 8-bit TIFF: every tile a few hundred bytes of zeros (2.7 MB here)."""
    blob = zlib.compress(bytes(tile * tile), 9)
    n = -(-w // tile) * -(-h // tile)
    entries = [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 8), (259, 3, 1, 8), (262, 3, 1, 1), (277, 3, 1, 1),
               (322, 3, 1, tile), (323, 3, 1, tile)]
    ifd_size = 2 + 12 * (len(entries) + 2) + 4
    offsets_at = 8 + ifd_size
    counts_at = offsets_at + 4 * n
    data_at = counts_at + 4 * n
    entries += [(324, 4, n, offsets_at), (325, 4, n, counts_at)]
    def entry(tag, kind, count, value):
        return struct.pack("<HHI", tag, kind, count) + (struct.pack("<HH", value, 0) if kind == 3
                                                         else struct.pack("<I", value))

    ifd = struct.pack("<H", len(entries)) + b"".join(entry(*e) for e in entries) + struct.pack("<I", 0)
    offsets = struct.pack(f"<{n}I", *(data_at + k * len(blob) for k in range(n)))
    counts = struct.pack(f"<{n}I", *([len(blob)] * n))
    path.write_bytes(b"II*\x00" + struct.pack("<I", 8) + ifd + offsets + counts + blob * n)


MAKERS = {"png": huge_png, "jpg": huge_jpeg, "bmp": huge_bmp, "gif": huge_gif, "tif": huge_tiled_tiff}


@pytest.fixture
def no_decoding(monkeypatch):
    """Any attempt to decode pixels fails the test."""
    def refuse(*_args, **_kwargs):
        raise AssertionError("the image was decoded before its size was checked")

    monkeypatch.setattr(ImageFile.ImageFile, "load", refuse)
    monkeypatch.setattr(tifffile.TiffPage, "asarray", refuse)


@pytest.mark.parametrize("suffix", sorted(MAKERS))
def test_a_huge_image_is_refused_from_its_header_naming_file_size_and_limit(suffix, tmp_path, no_decoding):
    path = tmp_path / f"huge.{suffix}"
    MAKERS[suffix](path)
    with pytest.raises(BadInputError) as err:
        read_image(path)
    message = str(err.value)
    assert str(path) in message and "50000 x 50000 px" in message and f"{MAX_IMAGE_PIXELS / 1e6:.0f} Mpx" in message
    assert "\n" not in message


def test_the_tiled_tiff_of_the_report_is_the_size_it_claims(tmp_path):
    path = tmp_path / "huge.tif"
    huge_tiled_tiff(path)
    assert 2.0e6 < path.stat().st_size < 3.5e6
    with tifffile.TiffFile(path) as tif:
        assert tif.pages[0].shape == (HUGE, HUGE) and tif.pages[0].is_tiled


@pytest.mark.parametrize("suffix", ["png", "jpg", "bmp", "gif"])
def test_headers_give_the_size_of_real_files(suffix, tmp_path):
    path = tmp_path / f"small.{suffix}"
    Image.fromarray(np.full((37, 53), 90, np.uint8)).save(path)
    assert header_size(path) == (53, 37)


@pytest.mark.parametrize("suffix", ["png", "jpg", "bmp", "gif", "tif", "webp"])
def test_the_limit_is_on_width_times_height_for_every_format(suffix, tmp_path):
    path = tmp_path / f"frame.{suffix}"
    rng = np.random.default_rng(1)
    image = rng.integers(0, 255, (40, 50), dtype=np.uint8)
    if suffix == "tif":
        tifffile.imwrite(path, image)
    else:
        Image.fromarray(image).save(path)
    assert read_image(path, max_pixels=2000).shape[:2] == (40, 50)
    with pytest.raises(BadInputError, match=r"50 x 40 px"):
        read_image(path, max_pixels=1999)


def test_a_jpeg_with_large_metadata_before_its_frame_header(tmp_path):
    path = tmp_path / "exif.jpg"
    Image.fromarray(np.full((30, 20), 100, np.uint8)).save(path)
    data = path.read_bytes()
    app1 = b"\xff\xe1" + struct.pack(">H", 60002) + b"Exif\x00\x00" + bytes(59994)
    path.write_bytes(data[:2] + app1 * 3 + data[2:])
    assert header_size(path) == (20, 30)
    assert read_image(path).shape == (30, 20)
