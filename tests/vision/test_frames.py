"""Bad input gets a clear one-line error naming what is wrong."""

from __future__ import annotations

import numpy as np
import pytest
import tifffile
from PIL import Image

from fibrobot_core.analysis import analyze_image
from fibrobot_core.errors import BadInputError
from fibrobot_core.vision.frames import as_grey_frame, read_image


def good_frame():
    rng = np.random.default_rng(0)
    img = rng.normal(10, 2, (64, 64))
    img[30:34, 5:60] = 150
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize(
    "array, message",
    [
        (np.zeros((0, 0), np.uint8), "0x0"),
        (np.zeros((1, 1), np.uint8), "1x1"),
        (np.zeros((64, 64), np.uint8), "all black"),
        (np.full((64, 64), 255, np.uint8), "uniform"),
        (np.full((64, 64), np.nan), "NaN"),
        (np.zeros((4, 64, 64), np.uint8), "2D grey image"),
        (np.zeros((64, 64), bool), "binary mask"),
        (np.full((64, 64), 300.0), "float image values"),
        (np.zeros((64, 64), np.complex64), "unsupported pixel type"),
    ],
)
def test_bad_arrays_are_refused_with_reason(array, message):
    with pytest.raises(BadInputError, match=message):
        analyze_image(array, um_per_px=2.0)


def test_saturated_frame_is_refused():
    img = good_frame()
    img[:, :40] = 255
    with pytest.raises(BadInputError, match="saturated; lower the exposure"):
        analyze_image(img, um_per_px=2.0)


def test_nan_in_a_single_pixel_is_refused():
    img = good_frame().astype(np.float32)
    img[3, 3] = np.nan
    with pytest.raises(BadInputError, match="NaN"):
        analyze_image(img, um_per_px=2.0)


@pytest.mark.parametrize("um_per_px", [0, -1, float("nan"), float("inf"), "2"])
def test_bad_pixel_size_is_refused(um_per_px):
    with pytest.raises(BadInputError, match="um_per_px"):
        analyze_image(good_frame(), um_per_px=um_per_px)


def test_grey_stored_as_rgb_reads_as_grey_without_warning():
    g = good_frame()
    frame, warnings = as_grey_frame(np.dstack([g, g, g]))
    assert np.array_equal(frame, g) and warnings == []


def test_colour_image_becomes_luminance_with_warning():
    g = good_frame()
    rgb = np.dstack([g, g // 2, g])
    frame, warnings = as_grey_frame(rgb, name="x.png")
    assert frame.shape == g.shape and frame.dtype == np.uint8
    assert warnings == ["x.png: colour image converted to luminance"]


def test_float_frame_in_8bit_units_is_accepted():
    frame, _ = as_grey_frame(good_frame().astype(np.float64))
    assert frame.dtype == np.uint8


def test_read_missing_empty_truncated_and_non_image_files(tmp_path):
    with pytest.raises(BadInputError, match="no such file"):
        read_image(tmp_path / "nope.png")
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    with pytest.raises(BadInputError, match="file is empty"):
        read_image(empty)
    text = tmp_path / "notes.png"
    text.write_text("not an image")
    with pytest.raises(BadInputError, match="not an image file"):
        read_image(text)
    with pytest.raises(BadInputError, match="is a folder"):
        read_image(tmp_path)
    for suffix, save in ((".png", lambda p: Image.fromarray(good_frame()).save(p)),
                         (".jpg", lambda p: Image.fromarray(good_frame()).save(p, quality=90)),
                         (".tif", lambda p: tifffile.imwrite(p, np.tile(good_frame(), (8, 8))))):
        whole = tmp_path / f"whole{suffix}"
        save(whole)
        cut = tmp_path / f"cut{suffix}"
        data = whole.read_bytes()
        cut.write_bytes(data[: len(data) // 2])
        with pytest.raises(BadInputError, match="truncated"):
            read_image(cut)


def test_read_16bit_png_and_tiff(tmp_path):
    img = (good_frame().astype(np.uint16) * 257)
    tifffile.imwrite(tmp_path / "a.tif", img)
    Image.fromarray(img).save(tmp_path / "a.png")
    for name in ("a.tif", "a.png"):
        out = read_image(tmp_path / name)
        assert out.dtype == np.uint16 and np.array_equal(out, img), name


def test_float_frame_normalised_to_one_is_refused():
    with pytest.raises(BadInputError, match="looks normalised"):
        as_grey_frame(good_frame() / 255.0)


def test_twelve_bit_saturation_is_detected():
    img = np.full((64, 64), 4095, np.uint16)
    img[:10] = 100
    from fibrobot_core.analysis import VisionParams
    from fibrobot_core.vision import SegmentationParams

    params = VisionParams(segmentation=SegmentationParams(sixteen_bit_depth=12))
    with pytest.raises(BadInputError, match="saturated"):
        analyze_image(img, um_per_px=2.0, params=params)


def test_tiff_variants(tmp_path):
    g = good_frame()
    tifffile.imwrite(tmp_path / "stack.tif", np.stack([g, g]))
    with pytest.raises(BadInputError, match="2 pages; Fibrobot analyses one frame per file"):
        read_image(tmp_path / "stack.tif")
    tifffile.imwrite(tmp_path / "planar.tif", np.stack([g, g, g]), planarconfig="separate", photometric="rgb")
    frame, warnings = as_grey_frame(read_image(tmp_path / "planar.tif"))
    assert np.array_equal(frame, g) and not warnings
    tifffile.imwrite(tmp_path / "white.tif", 255 - g, photometric="miniswhite")
    assert np.array_equal(read_image(tmp_path / "white.tif"), g)


def test_cmyk_jpeg_and_grey_alpha_png(tmp_path):
    g = good_frame()
    Image.fromarray(g).convert("CMYK").save(tmp_path / "cmyk.jpg", quality=95)
    frame, _ = as_grey_frame(read_image(tmp_path / "cmyk.jpg"))
    assert np.abs(frame.astype(int) - g).max() < 20
    Image.fromarray(g).convert("LA").save(tmp_path / "la.png")
    frame, _ = as_grey_frame(read_image(tmp_path / "la.png"))
    assert np.array_equal(frame, g)


def test_image_too_large_to_decode_safely(tmp_path, monkeypatch):
    Image.fromarray(good_frame()).save(tmp_path / "big.png")
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 1000)
    with pytest.raises(BadInputError, match="too large to read safely"):
        read_image(tmp_path / "big.png")


@pytest.mark.parametrize("um_per_px", [1e-6, 1e308, True])
def test_implausible_pixel_sizes_are_refused(um_per_px):
    with pytest.raises(BadInputError, match="pixel size"):
        analyze_image(good_frame(), um_per_px=um_per_px)


def test_numpy_pixel_size_is_accepted():
    analyze_image(good_frame(), um_per_px=np.float32(2.0))
