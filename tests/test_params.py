"""Typed parameter sets: TOML round trip and errors that name the field."""

from __future__ import annotations

import pytest

from fibrobot_core.analysis import VisionParams
from fibrobot_core.errors import ParameterError
from fibrobot_core.params import describe, load_params, params_from_mapping, save_params, validate
from fibrobot_core.vision import SegmentationParams


def test_defaults_follow_spec_and_table_v():
    p = VisionParams()
    assert p.segmentation.global_threshold == 30
    assert (p.segmentation.t_low, p.segmentation.t_high, p.segmentation.t_step) == (20, 160, 5)
    assert p.segmentation.intact_fraction == 0.95
    assert p.segmentation.max_debris_diameter_px == 100
    assert p.skeleton.max_fiber_width_um == 50
    assert p.skeleton.bond_branch_distance_um == 100


def test_round_trip_through_toml(tmp_path):
    p = params_from_mapping(VisionParams, {"segmentation": {"t_low": 25, "method": "global"}})
    path = tmp_path / "p.toml"
    save_params(p, path)
    assert load_params(VisionParams, path) == p
    assert "t_low = 25" in path.read_text()


@pytest.mark.parametrize(
    "text, message",
    [
        ("[segmentation]\nt_low = 300\n", r"segmentation.t_low = 300 is out of range: allowed 1 .. 254 grey \(8-bit\)"),
        ("[segmentation]\nt_lo = 3\n", "unknown parameter 't_lo' in \\[segmentation\\]"),
        ("[segmentaton]\n", "unknown parameter 'segmentaton'"),
        ("[segmentation]\nmethod = 'otsu'\n", "allowed values are 'iterative', 'global'"),
        ("[segmentation]\nt_low = 'low'\n", "expected a number"),
        ("[segmentation]\nt_low = 2.5\n", "expected a whole number"),
        ("[segmentation]\nt_low = 170\n", "t_low \\(170\\) must be below segmentation.t_high \\(160\\)"),
        ("segmentation = 5\n", "must be a table"),
        ("[segmentation\nt_low = 3", "not valid TOML"),
    ],
)
def test_malformed_files_name_the_field(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=message):
        load_params(VisionParams, path)


def test_missing_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_params(VisionParams, tmp_path / "none.toml")


def test_validate_catches_values_set_in_code():
    with pytest.raises(ParameterError, match="intact_fraction"):
        validate(VisionParams(segmentation=SegmentationParams(intact_fraction=2.0)))


def test_every_parameter_documents_unit_and_meaning():
    for cls in (SegmentationParams,):
        for row in describe(cls):
            assert row["doc"], row["name"]
            assert "unit" in row


def test_printed_template_loads_back_to_the_defaults(tmp_path, capsys):
    from fibrobot_core.automation.run_params import RunParams
    from fibrobot_core.cli import main

    assert main(["params"]) == 0
    path = tmp_path / "template.toml"
    path.write_text(capsys.readouterr().out)
    assert load_params(RunParams, path) == RunParams()  # the whole tree: vision, rules, 3D, motion
    assert "# side of the mean filter" in path.read_text()


def test_non_utf8_and_huge_numbers_are_parameter_errors(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"# caf\xe9\n[segmentation]\nt_low = 25\n")
    with pytest.raises(ParameterError, match="not UTF-8"):
        load_params(VisionParams, path)
    path.write_text("[skeleton]\nmax_spur_um = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match="max_spur_um"):
        load_params(VisionParams, path)
    path.write_text("[segmentation]\nt_low = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match="t_low"):
        load_params(VisionParams, path)
    path.write_bytes("\ufeff[segmentation]\nt_low = 25\n".encode())  # a BOM from Windows editors
    assert load_params(VisionParams, path).segmentation.t_low == 25
