"""A calibration made at another zoom than the cycles' (the wizard can zoom first): it moves the
cycles to that zoom once the mode's manipulators are all calibrated there, else it stays stored
and the calibrations in use are kept."""

from __future__ import annotations

import copy

import pytest

from fibrobot_core.calibration.store import CalibrationStore, load_calibration
from fibrobot_core.errors import BadInputError


def _at_zoom(store: CalibrationStore, cal, zoom: float):
    doc = copy.deepcopy(cal.document)  # (the matrices stand in for ones measured at that zoom)
    doc["zoom"] = zoom
    return load_calibration(store.save(doc))


@pytest.mark.slow  # calibrates at a second zoom, ~10 s
def test_a_calibration_at_another_zoom_waits_for_the_others_then_moves_the_cycles(dry_rig, tmp_path):
    store = CalibrationStore(tmp_path / "store")
    n3 = _at_zoom(store, dry_rig.calibrations["N"], 3.0)
    before = dict(dry_rig.calibrations)
    with pytest.raises(BadInputError, match=r"keep the 2X calibrations until S is calibrated at 3X"):
        dry_rig.use_calibration(n3.path)
    assert dry_rig.zoom == 2.0 and dry_rig.calibrations == before  # nothing changed
    _at_zoom(store, dry_rig.calibrations["S"], 3.0)
    dry_rig.use_calibration(n3.path)
    assert dry_rig.zoom == 3.0 and dry_rig.calibrations["N"].path == n3.path and dry_rig.calibrations["S"].zoom == 3.0
    # the optics were not zoomed here: cycles are refused until they are
    assert "optics are at zoom 2.00 but the calibrations are for zoom 3: set the zoom to 3" in dry_rig.refuse_cycle()
