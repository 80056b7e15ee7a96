"""Bit depth of 16-bit frames (issue 15): forced, from the source (camera
pixel format, TIFF metadata), else from the values with a warning."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tifffile

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.cli import main
from fibrobot_core.errors import BadInputError, ParameterError
from fibrobot_core.params import params_from_mapping
from fibrobot_core.vision.bit_depth import bits_of_pixel_format, significant_bits, tiff_significant_bits
from fibrobot_core.vision.frame_warnings import code_of
from tests.vision.drawing import frame, stroke, to_uint8


def _grey():
    img = frame((300, 700), background=10, seed=4, noise=2.5)
    return to_uint8(stroke(img, [(80, 150), (620, 160)], 11, 120))


def _twelve_bit_low():
    return np.rint(_grey() * (4095 / 255)).astype(np.uint16)


def _codes(result):
    return [code_of(w) for w in result.warnings]


def test_twelve_bit_data_aligned_low_is_read_as_twelve_bit_with_a_warning():
    result = analyze_image(_twelve_bit_low(), um_per_px=2.24)
    assert "bit-depth-12-low" in _codes(result)
    assert [o.object_class for o in result.objects] == ["fiber"]
    assert result.to_dict()["warning_codes"] == _codes(result)


def test_twelve_bit_data_aligned_high_is_read_on_the_sixteen_bit_scale_with_a_warning():
    result = analyze_image(_twelve_bit_low() << 4, um_per_px=2.24)
    assert "bit-depth-12-high" in _codes(result)
    assert [o.object_class for o in result.objects] == ["fiber"]


def test_sixteen_bit_data_needs_no_warning():
    result = analyze_image(_grey().astype(np.uint16) * 257, um_per_px=2.24)
    assert not any(c.startswith("bit-depth") for c in _codes(result))
    assert [o.object_class for o in result.objects] == ["fiber"]


def test_params_force_the_depth_and_the_source_is_believed_without_a_warning():
    forced = params_from_mapping(VisionParams, {"segmentation": {"sixteen_bit_depth": 16}})
    result = analyze_image(_twelve_bit_low(), um_per_px=2.24, params=forced)
    assert result.objects == [] and not any(c.startswith("bit-depth") for c in _codes(result))
    from_camera = analyze_image(_twelve_bit_low(), um_per_px=2.24, significant_bits=bits_of_pixel_format("Mono12"))
    assert [o.object_class for o in from_camera.objects] == ["fiber"] and from_camera.warnings == []


def test_the_rules_on_the_values():
    assert significant_bits(np.array([[16, 4080], [0, 65520]], np.uint16))[0] == 16
    bits, (warning,) = significant_bits(np.array([[1, 4095], [0, 7]], np.uint16))
    assert bits == 12 and warning.code == "bit-depth-12-low" and "4095" in warning
    assert significant_bits(np.array([[1, 40000]], np.uint16)) == (16, [])
    assert significant_bits(np.array([[1, 200]], np.uint8)) == (8, [])


def test_pixel_formats_and_bad_depths():
    assert [bits_of_pixel_format(f) for f in ("Mono8", "Mono12", "Mono12p", "Mono16")] == [8, 12, 12, 16]
    with pytest.raises(BadInputError, match="RGB8.*Mono8"):
        bits_of_pixel_format("RGB8")
    with pytest.raises(ParameterError, match="9..16"):
        params_from_mapping(VisionParams, {"segmentation": {"sixteen_bit_depth": 6}})
    with pytest.raises(BadInputError, match="significant_bits"):
        analyze_image(_twelve_bit_low(), um_per_px=2.24, significant_bits=20)


def test_tiff_metadata_gives_the_depth_and_the_cli_reports_codes(tmp_path, capsys):
    tagged, untagged = tmp_path / "tagged.tif", tmp_path / "untagged.tif"
    tifffile.imwrite(tagged, _twelve_bit_low(), extratags=[(281, "H", 1, 4095, True)])  # MaxSampleValue
    tifffile.imwrite(untagged, _twelve_bit_low())
    assert tiff_significant_bits(tagged) == 12 and tiff_significant_bits(untagged) is None
    code = main(["analyze", str(tagged), str(untagged), "--um-per-px", "2.24"])
    out = capsys.readouterr()
    assert code == 0
    first, second = json.loads(out.out)["images"]
    assert first["warning_codes"] == [] and len(first["objects"]) == 1
    assert second["warning_codes"] == ["bit-depth-12-low"] and len(second["objects"]) == 1
    assert "no value above 4095" in out.err and "untagged.tif" in out.err
