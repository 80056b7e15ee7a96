"""The calibration store: versioned files, history, and the checks."""

from __future__ import annotations

import datetime as dt
import json

import numpy as np
import pytest

from fibrobot_core.calibration.store import (
    CalibrationStore,
    calibration_from_document,
    check_calibration,
    load_calibration,
)
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.optics import fibrobot2_cameras

# two cameras as Fibrobot II's: camera 1 west, camera 2 east (the checks refuse them the other way round)
CAMERAS = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0), seed=None)


def _document(manipulator="N", zoom=3.0, created="2026-12-01T10:00:00+00:00", rig="Fibrobot II (simulated)"):
    return {"format": "fibrobot.calibration", "version": 1, "created": created, "manipulator": manipulator,
            "rig": {"name": rig, "profile": "x.toml"}, "zoom": zoom, "partial": False,
            "cameras": [{"name": f"camera {k + 1}", "serial": f"SIM-{k}", "P": cam.P.tolist()}
                        for k, cam in enumerate(CAMERAS)]}


def test_history_keeps_every_calibration_oldest_first(tmp_path):
    store = CalibrationStore(tmp_path)
    a = store.save(_document(created="2026-12-01T10:00:00+00:00"))
    b = store.save(_document(created="2026-12-03T10:00:00+00:00"))
    c = store.save(_document(created="2026-12-03T10:00:00+00:00"))  # same second: a new file, not an overwrite
    store.save(_document(manipulator="S", zoom=1.0))
    assert len({a, b, c}) == 3 and a.name == "20261201T100000Z_N_3x.json"
    history = store.history("N")
    assert [h.path for h in history] == [a, b, c]
    assert store.latest("N").path == c
    assert store.latest("S", zoom=3.0) is None and store.latest("S", zoom=1.0).zoom == 1.0
    assert np.array_equal(store.latest("N").matrices[0], CAMERAS[0].P)


def test_checks_refuse_another_zoom_or_rig_and_flag_age():
    cal = calibration_from_document(_document())
    now = dt.datetime(2026, 12, 10, tzinfo=dt.UTC)
    assert check_calibration(cal, zoom=3.0, profile_name="Fibrobot II (simulated)", now=now) == []
    (zoom,) = check_calibration(cal, zoom=5.0, profile_name=None, now=now)
    assert "made at 3X; the optics are at 5X" in zoom
    (rig,) = check_calibration(cal, zoom=None, profile_name="Fibrobot I (simulated)", now=now)
    assert "is for rig 'Fibrobot II (simulated)'" in rig
    (age,) = check_calibration(cal, zoom=3.0, profile_name=None, max_age_days=7, now=now)
    assert "9 days old (limit 7)" in age


@pytest.mark.parametrize("text, message", [
    ("{not json", "is corrupt"),
    ('{"hello": 1}', "not a Fibrobot calibration"),
    ('{"format": "fibrobot.calibration", "version": 9}', "format version 9"),
    ('{"format": "fibrobot.calibration", "version": 1, "created": "yesterday", "manipulator": "N", "cameras": []}',
     "damaged"),
    ('{"format": "fibrobot.calibration", "version": 1, "created": "2026-12-01T10:00:00+00:00", "manipulator": "N",'
     ' "cameras": [{"name": "c", "P": [[1, 2], [3, 4]]}]}', "P must be a finite 3 x 4 matrix"),
])
def test_corrupt_or_foreign_files_are_named(tmp_path, text, message):
    path = tmp_path / "c.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(BadInputError, match=message):
        load_calibration(path)


def test_history_skips_and_reports_unreadable_files(tmp_path):
    store = CalibrationStore(tmp_path)
    store.save(_document())
    (tmp_path / "broken.json").write_text("{", encoding="utf-8")
    assert len(store.history()) == 1
    assert len(store.problems) == 1 and "corrupt" in store.problems[0]
    json.loads(next(tmp_path.glob("2026*.json")).read_text(encoding="utf-8"))  # human-readable JSON


def test_older_files_without_an_applied_distortion_load_with_none(tmp_path):
    """Files from before the distortion was applied: no "distortion" at all, or one reported without
    "applied" (the matrices were solved without it): no distortion for either."""
    bare = _document()
    reported = _document()
    for cam in reported["cameras"]:
        cam["distortion"] = {"k1": 2e-9, "k2": 0.0, "max_shift_px": 8.0, "significant": True}
    for doc in (bare, reported):
        path = tmp_path / f"{len(list(tmp_path.iterdir()))}.json"
        path.write_text(json.dumps(doc), encoding="utf-8")
        assert load_calibration(path).distortions == [None, None]


def test_an_applied_distortion_round_trips_and_a_damaged_one_is_named(tmp_path):
    doc = _document()
    doc["cameras"][0]["distortion"] = {"k1": 1.5e-9, "k2": -2e-16, "max_shift_px": 6.0, "significant": True,
                                       "centre_px": [1225.5, 1027.5], "applied": True}
    path = CalibrationStore(tmp_path).save(doc)
    first, second = load_calibration(path).distortions
    assert second is None
    assert (first.k1, first.k2, first.centre_px) == (1.5e-9, -2e-16, (1225.5, 1027.5))
    del doc["cameras"][0]["distortion"]["centre_px"]
    with pytest.raises(BadInputError, match="damaged: camera 'camera 1''s distortion needs k1, k2 and centre_px"):
        calibration_from_document(doc)
