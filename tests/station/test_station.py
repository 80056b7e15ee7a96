"""The station headless: the stop latch, refusals before motion, the data folder, trials' counts."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import BadInputError
from fibrobot_core.station.data_dir import DataDir, rig_slug
from fibrobot_core.station.station import CycleRefused, Station, Stopped
from fibrobot_core.station.trials import run_trials


@pytest.fixture
def station(stereo_calibration):
    st = Station("dry-fiber", calibration=stereo_calibration)
    yield st
    st.close()


def test_a_stop_is_latched_until_resumed_and_nothing_the_stopped_procedure_does_clears_it(station):
    seen = []
    station.events.stopped.connect(lambda why, problems: seen.append((why, problems)))
    before = station.positions()
    assert station.stop_all("test stop") == [] and seen == [("test stop", [])]
    with pytest.raises(Stopped, match="nothing moves until you resume"):
        station.jog("N.x", 50.0)
    with pytest.raises(CycleRefused, match="stopped"):
        station.cycle()
    station.control.reset()  # what a procedure does at its start: the latch still holds
    with pytest.raises(Stopped):
        station.gripper("N", True)
    assert station.positions() == before  # nothing moved
    station.resume()
    station.jog("N.x", 50.0)
    assert station.positions()["N.x"] == pytest.approx(before["N.x"] + 50.0, abs=0.5)


def test_a_cycle_at_another_zoom_is_refused_before_anything_moves(station):
    refused = []
    station.events.refused.connect(refused.append)
    station.set_imaging({"zoom": 3.0})
    before = station.positions()
    with pytest.raises(CycleRefused, match="optics are at zoom 3.00 but the calibrations are for zoom 2"):
        station.cycle()
    assert station.positions() == before and refused and "set the zoom to 2" in refused[0]


def test_an_explicit_calibration_that_lacks_the_mode_is_refused_not_replaced(stereo_calibration, tmp_path):
    with pytest.raises(BadInputError, match="no calibration of .* at zoom 3.*zooms 2"):
        Station("bond", calibration=stereo_calibration, zoom=3.0)
    with pytest.raises(BadInputError, match="no such file or folder"):
        Station("bond", calibration=tmp_path / "nowhere")


def test_the_data_folder_is_the_users_or_the_chosen_one(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBROBOT_DATA_DIR", str(tmp_path / "env"))
    assert DataDir.default().root == tmp_path / "env"
    chosen = DataDir.chosen(tmp_path / "mine")
    slug = "fibrobot-ii-simulated"
    assert chosen.calibrations("Fibrobot II (simulated)") == tmp_path / "mine" / "calibrations" / slug
    assert chosen.imaging("x").parent == chosen.calibrations("x") and chosen.runs == tmp_path / "mine" / "runs"
    monkeypatch.delenv("FIBROBOT_DATA_DIR")
    assert "fibrobot" in str(DataDir.default().root) and rig_slug("--") == "rig"


def test_trials_refuse_a_count_below_one(station):
    for n in (0, -3):
        with pytest.raises(BadInputError, match="at least 1"):
            run_trials(station, n)


def test_image_files_opened_in_the_station_take_their_depth_from_the_tiff_metadata(station, tmp_path):
    """File > Open images: a 12-bit TIFF that says so is read as 12-bit without a guess's warning."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np
    import tifffile

    from fibrobot_core.station.views import analyze_files
    from fibrobot_core.vision.frame_warnings import code_of

    grey = np.full((400, 600), 10.0)
    grey[190:201, 50:550] = 140.0  # one fiber, 500 px long
    twelve = np.rint(grey * 4095 / 255).astype(np.uint16)
    tagged, untagged = tmp_path / "tagged.tif", tmp_path / "untagged.tif"
    tifffile.imwrite(tagged, twelve, extratags=[(281, "H", 1, 4095, True)])  # MaxSampleValue
    tifffile.imwrite(untagged, twelve)
    with ThreadPoolExecutor(2) as pool:
        _, (with_tag,) = analyze_files(station, [tagged], pool, um_per_px=2.24)
        _, (without,) = analyze_files(station, [untagged], pool, um_per_px=2.24)
    assert "bit-depth-12-low" in [code_of(w) for w in without.warnings]
    assert "bit-depth-12-low" not in [code_of(w) for w in with_tag.warnings]
    assert [o.object_class for o in with_tag.objects] == ["fiber"]
