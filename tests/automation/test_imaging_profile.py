"""Imaging profiles per zoom level."""

from __future__ import annotations

import dataclasses

import pytest

from fibrobot_core.analysis import VisionParams
from fibrobot_core.automation.imaging_profile import ImagingProfile, ImagingProfileStore
from fibrobot_core.errors import ParameterError
from fibrobot_core.vision import SegmentationParams


def _profile(zoom=2.0, **kw):
    vision = VisionParams(segmentation=SegmentationParams(t_low=25, t_high=150))
    base = dict(zoom=zoom, exposure_us=15000.0, gain_db=3.0, backlight_percent=80.0, um_per_px=2.24, vision=vision)
    base.update(kw)
    return ImagingProfile(**base)


def test_a_profile_saved_for_a_zoom_comes_back_for_that_zoom_only(tmp_path):
    store = ImagingProfileStore(tmp_path / "imaging")
    path = store.save(_profile(2.0))
    store.save(_profile(4.5, exposure_us=40000.0))
    assert path.name == "zoom-2x.toml" and not list((tmp_path / "imaging").glob("*.tmp"))
    got = store.for_zoom(2.001)
    assert got.exposure_us == 15000.0 and got.vision.segmentation.t_low == 25 and got.saved_at
    assert store.for_zoom(4.5).exposure_us == 40000.0
    assert store.for_zoom(3.0) is None
    assert [p.zoom for p in store.profiles()] == [2.0, 4.5]
    # saving again replaces that zoom's profile
    store.save(_profile(2.0, backlight_percent=50.0))
    assert store.for_zoom(2.0).backlight_percent == 50.0 and len(store.profiles()) == 2


@pytest.mark.parametrize("field, value, words", [
    ("exposure_us", 1.0, "exposure_us"), ("gain_db", 99.0, "gain_db"), ("backlight_percent", 120.0, "backlight"),
    ("um_per_px", 0.0, "um_per_px"), ("zoom", -1.0, "zoom")])
def test_out_of_range_settings_are_refused_naming_the_field(tmp_path, field, value, words):
    with pytest.raises(ParameterError, match=words):
        ImagingProfileStore(tmp_path).save(dataclasses.replace(_profile(), **{field: value}))
    assert not list(tmp_path.glob("*"))


def test_a_broken_profile_file_is_named_with_what_to_do(tmp_path):
    (tmp_path / "zoom-2x.toml").write_text("zoom = 2\nexposure_us = [", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"zoom-2x\.toml is not valid TOML.*imaging setup wizard"):
        ImagingProfileStore(tmp_path).for_zoom(2.0)
    (tmp_path / "zoom-2x.toml").write_text("zoom = 2.0\nexposure_us = 1e4\ngain_db = 0.0\nbacklight_percent = 50.0\n"
                                           "um_per_px = 2.2\n[vision.segmentation]\nt_lo = 3\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="t_lo"):
        ImagingProfileStore(tmp_path).for_zoom(2.0)
