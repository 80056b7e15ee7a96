"""The imaging setup's flat field: the dark and backlight frames captured (backlight off; no sample),
kept with the zoom's imaging profile, stale after a change of exposure or gain or after 7 days, and
fed to the analysis (issue 15, Deliver 7)."""

from __future__ import annotations

import tomllib
from datetime import UTC, datetime, timedelta
from types import SimpleNamespace

import numpy as np
import pytest

from fibrobot_core.automation.imaging_profile import ImagingProfile, ImagingProfileStore
from fibrobot_core.errors import BadInputError
from fibrobot_core.station.bench import open_bench
from fibrobot_core.station.events import StationEvents
from fibrobot_core.station.imaging import StationImaging


@pytest.fixture(scope="module")
def bench():
    b = open_bench(zoom=2.0, seed=0)  # the built-in Fibrobot II: its realistic cameras
    yield b
    b.close()


def imaging(bench, folder, said=None):
    said = [] if said is None else said
    return StationImaging(bench, ImagingProfileStore(folder), StationEvents(), said.append)


def bright_share(frame: np.ndarray) -> float:
    """The share of the frame far above its background (fibers and debris)."""
    grey = frame.astype(float) * (255.0 / (4095 if frame.dtype == np.uint16 else 255))
    return float(np.mean(grey > np.median(grey) + 30))


def test_the_dark_and_backlight_frames_are_captured_and_the_lights_put_back(bench, tmp_path):
    rig = bench.rig
    rig.backlight.set_intensity_percent(80.0)
    lit = bench.cameras[0].grab().image
    assert bright_share(lit) > 0.005  # fibers in view
    captured = imaging(bench, tmp_path).capture_flat_field(frames=4)
    assert len(captured.frames) == 2 and captured.record.cameras == ("camera 1", "camera 2")
    ff = captured.frames[0]
    assert ff.dark.dtype == lit.dtype and ff.dark.shape == lit.shape  # the camera's own frames (Mono12)
    assert np.median(ff.dark) < np.median(ff.backlight)  # the backlight's leak through the polarizers
    assert bright_share(ff.backlight) < 0.0005  # no sample in view
    assert np.mean(ff.dark > np.median(ff.dark) + 200) > 1e-4  # the hot pixels show in the dark
    assert rig.backlight.intensity_percent == 80.0  # the light as it was
    assert bright_share(bench.cameras[0].grab().image) > 0.005  # and the sample back in view
    rig.backlight.set_intensity_percent(100.0)


def test_a_real_rig_needs_the_operator_to_remove_the_sample(bench):
    real = SimpleNamespace(rig=bench.rig, cameras=bench.cameras, simulation=None, acquisition=bench.acquisition)
    from fibrobot_core.station.flat_field_capture import capture_backlight

    with pytest.raises(BadInputError, match="take the sample off the stage"):
        capture_backlight(real, 2)
    assert capture_backlight(real, 1, sample_removed=True)[0].shape == bench.cameras[0].image_shape


def test_the_flat_field_is_kept_with_the_zoom_profile_and_used_until_stale(bench, tmp_path):
    said: list[str] = []
    station_imaging = imaging(bench, tmp_path, said)
    captured = station_imaging.capture_flat_field(frames=2)
    assert station_imaging.flat_fields() is captured.frames  # the capture is tried at once
    cam = bench.cameras[0]
    profile = ImagingProfile(zoom=2.0, exposure_us=cam.exposure_us, gain_db=cam.gain_db, backlight_percent=100.0,
                             um_per_px=bench.rig.optics.um_per_px())
    path = station_imaging.save_profile(profile)
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["flat_field"]["file"] == "zoom-2x.flatfield.npz" and (tmp_path / "zoom-2x.flatfield.npz").is_file()
    assert doc["flat_field"]["exposure_us"] == cam.exposure_us
    # another session: the zoom's profile brings its flat field
    again = imaging(bench, tmp_path, said)
    frames = again.flat_fields()
    assert frames is not None and np.array_equal(frames[1].backlight, captured.frames[1].backlight)
    assert again.flat_field_state() == {"captured_at": captured.record.captured_at, "source": "profile",
                                        "stale": None}
    start = cam.exposure_us
    try:
        for c in bench.cameras:
            c.set_exposure_us(start * 1.5)
        assert again.flat_fields() is None  # stale: not used
        assert "exposure" in again.flat_field_state()["stale"]
        assert any("flat field not used" in s and "capture the dark and backlight frames again" in s for s in said)
    finally:
        for c in bench.cameras:
            c.set_exposure_us(start)
    assert again.flat_fields() is not None
    record = again.captured or ImagingProfileStore(tmp_path).for_zoom(2.0).flat_field
    old = datetime.strptime(record.captured_at, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=UTC) + timedelta(days=8)
    assert "days ago" in record.stale(exposure_us=start, gain_db=cam.gain_db, now=old)
    assert record.stale(exposure_us=start, gain_db=cam.gain_db + 3.0).startswith("captured at gain")
