"""A calibration is checked when it is loaded, before anything moves: the manipulator's name, the
cameras' identities and order, which camera is west of the other (from the matrices), the zoom.
One that cannot be used is refused with what to do, never replaced by a new one (issue 19)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from fibrobot_core.calibration.camera_sides import camera_centre, east_of_first_um
from fibrobot_core.calibration.identity import CameraIdentity, RigIdentity
from fibrobot_core.calibration.store import (
    CalibrationStore,
    calibration_from_document,
    check_calibration,
    load_calibration,
)
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.optics import fibrobot2_cameras
from tests.calibration.edited_store import edited_store

RIG = "Fibrobot II (simulated)"
LOOK_AT = (2000.0, 1700.0, 0.0)


def _grid() -> np.ndarray:
    g = np.stack(np.meshgrid(*[np.linspace(-400, 400, 3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return g + np.asarray(LOOK_AT) + (0, 0, 300)


def _document(*, serials=("SIM-WEST", "SIM-EAST"), manipulator="N", zoom=2.0) -> dict:
    """A calibration of the simulated rig's two tilted cameras (camera 1 west, camera 2 east) in a
    frame like the stage's (x east): their true matrices, the points they saw."""
    west, east = fibrobot2_cameras(um_per_px=2.24, look_at_um=LOOK_AT, seed=1)
    cameras = []
    for k, (cam, serial) in enumerate(zip((west, east), serials)):
        entry = {"name": f"camera {k + 1}", "P": (cam.P / np.linalg.norm(cam.P)).tolist()}
        if serial is not None:
            entry.update(model="simulated Manta G-504B", serial=serial)
        cameras.append(entry)
    return {"format": "fibrobot.calibration", "version": 1, "created": "2026-12-01T10:00:00+00:00",
            "manipulator": manipulator, "rig": {"name": RIG, "profile": "x.toml"}, "zoom": zoom, "partial": False,
            "cameras": cameras, "points": [{"sensor_um": p.tolist(), "image_px": []} for p in _grid()]}


def _rig(*, serials=("SIM-WEST", "SIM-EAST"), names=("camera 1", "camera 2"), simulated=True,
         manipulators=("N", "S", "W")) -> RigIdentity:
    return RigIdentity(profile_name=RIG, layout="stereo", simulated=simulated, manipulators=manipulators,
                       cameras=tuple(CameraIdentity(n, "Manta G-504B", s) for n, s in zip(names, serials)))


def _check(doc, rig=None, warnings=None, zoom=2.0):
    cal = calibration_from_document(doc)
    return check_calibration(cal, zoom=zoom, profile_name=RIG, max_age_days=float("inf"), rig=rig,
                             warn=(warnings.append if warnings is not None else None))


def test_a_calibration_of_this_rig_passes_every_check():
    warnings = []
    assert _check(_document(), _rig(), warnings) == [] and warnings == []


def test_the_camera_centre_is_where_the_simulated_camera_sits():
    west, east = fibrobot2_cameras(um_per_px=2.24, look_at_um=LOOK_AT, seed=1)
    for cam in (west, east):
        assert np.allclose(camera_centre(cam.P / 7.0), cam.centre_um, atol=1e-6 * np.linalg.norm(cam.centre_um))
    assert west.centre_um[0] < LOOK_AT[0] < east.centre_um[0]


@pytest.mark.parametrize("name", ["../../x", "../../../../x", "/tmp/x", "Q", "n", "", "N/../S", 3, None])
def test_a_manipulator_outside_the_set_is_refused_by_the_loader(tmp_path, name):
    doc = _document()
    doc["manipulator"] = name
    path = tmp_path / "c.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(BadInputError, match=r"c\.json.*manipulator .*one of N, S, W") as err:
        load_calibration(path)
    assert "\n" not in str(err.value)
    with pytest.raises(BadInputError, match="manipulator"):
        CalibrationStore(tmp_path / "store").save(doc)
    assert not (tmp_path / "store").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["c.json"]


def test_a_store_never_gives_a_file_outside_the_set():
    with pytest.raises(BadInputError, match="manipulator"):
        calibration_from_document({**_document(), "manipulator": "../../x"})


def test_a_manipulator_this_rig_does_not_have_is_refused():
    (problem,) = _check(_document(manipulator="W"), _rig(manipulators=("N", "S")))
    assert "of manipulator W" in problem and "has N, S" in problem


def test_cameras_exchanged_in_the_file_are_refused():
    doc = _document()
    doc["cameras"].reverse()  # the entries exchanged: names, serials and matrices
    problems = _check(doc, _rig())
    assert any("camera 1 and camera 2 exchanged" in p for p in problems)
    assert any("recalibrate" in p for p in problems)


def test_matrices_exchanged_under_the_right_names_are_refused_by_the_geometry():
    doc = _document()
    a, b = doc["cameras"]
    a["P"], b["P"] = b["P"], a["P"]
    (problem,) = _check(doc, _rig())
    assert "camera 1 east of camera 2" in problem and "west" in problem and "recalibrate" in problem
    (offline,) = _check(doc)  # without a rig too: the matrices alone show it
    assert "camera 1 east of camera 2" in offline


def test_the_west_east_check_holds_in_a_manipulator_frame_turned_about_z():
    """S's frame is the stage's turned 180 degrees, W's 90: the check follows the images' rows (west to
    east), not a frame's axes."""
    for turn in (90.0, 180.0, -90.0):
        a = np.radians(turn)
        rot = np.array([[np.cos(a), -np.sin(a), 0, 0], [np.sin(a), np.cos(a), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        doc = _document()
        for cam in doc["cameras"]:
            cam["P"] = (np.asarray(cam["P"]) @ np.linalg.inv(rot)).tolist()  # P of points rot @ X
        for p in doc["points"]:
            p["sensor_um"] = (rot[:3, :3] @ np.asarray(p["sensor_um"])).tolist()
        assert _check(doc, _rig()) == []
        a, b = doc["cameras"]
        a["P"], b["P"] = b["P"], a["P"]
        assert "camera 1 east of camera 2" in _check(doc, _rig())[0]


def test_cameras_exchanged_on_the_rig_are_refused_by_their_serials():
    """The profile's serials exchanged (or the cameras re-cabled): camera 1 is another camera now."""
    (problem,) = _check(_document(), _rig(serials=("SIM-EAST", "SIM-WEST")))
    assert "camera 1 and camera 2 exchanged" in problem and "SIM-WEST" in problem


def test_another_camera_is_refused_by_its_serial():
    (problem,) = _check(_document(), _rig(serials=("SIM-WEST", "50-0536911111")))
    assert "camera 2" in problem and "SIM-EAST" in problem and "50-0536911111" in problem
    assert "recalibrate" in problem


def test_other_camera_names_or_counts_are_refused():
    (named,) = _check(_document(), _rig(names=("left", "right")))
    assert "cameras camera 1, camera 2" in named and "left, right" in named
    one = RigIdentity(profile_name=RIG, layout="top", simulated=True, manipulators=("N", "S"),
                      cameras=(CameraIdentity("camera 1", "", "SIM-TOP"),))
    (count,) = _check(_document(), one)
    assert "2 cameras" in count and "1" in count


def test_an_older_file_without_serials_is_accepted_with_a_warning_on_the_simulated_rig():
    warnings = []
    assert _check(_document(serials=(None, None)), _rig(), warnings) == []
    (warning,) = warnings
    assert "records no camera serial numbers" in warning and "recalibrate" in warning


def test_an_older_file_without_serials_is_refused_on_a_real_rig():
    (problem,) = _check(_document(serials=(None, None)), _rig(simulated=False, serials=("A1", "B2")))
    assert "records no camera serial numbers" in problem and "recalibrate" in problem


def test_a_camera_that_reports_no_serial_is_not_checked_by_it_and_said():
    """A replay camera (recorded frames) has no device to ask; its name and the geometry still count."""
    warnings = []
    assert _check(_document(), _rig(serials=("", "")), warnings) == []
    assert len(warnings) == 1 and "report no serial number" in warnings[0]


def test_a_calibration_at_another_zoom_is_refused():
    (problem,) = _check(_document(zoom=3.0), _rig(), zoom=2.0)
    assert "made at 3X; the optics are at 2X" in problem


def test_a_damaged_file_in_a_store_is_refused_when_the_newest_is_asked_for(tmp_path):
    store = CalibrationStore(tmp_path)
    store.save(_document())
    old = store.save({**_document(manipulator="S"), "created": "2026-11-01T10:00:00+00:00"})
    (tmp_path / "20261202T100000Z_S_2x.json").write_text("{", encoding="utf-8")  # S's newest, damaged
    assert store.latest("S").path == old  # the history skips it (and lists it) ...
    with pytest.raises(BadInputError, match=r"20261202T100000Z_S_2x\.json.*move it out of") as err:
        store.latest("S", refuse_damaged=True)  # ... what is to be used refuses it, naming it
    assert "\n" not in str(err.value)
    with pytest.raises(BadInputError, match=r"20261202T100000Z_S_2x\.json"):
        store.latest("N", refuse_damaged=True)  # any damaged file: which calibration it was is unknown


def test_checks_work_on_a_copy_only():
    doc = _document()
    before = copy.deepcopy(doc)
    _check(doc, _rig())
    assert doc == before


# -- on the simulated rig: the station loads and checks them before anything moves -------------------

def _exchange_entries(doc):
    doc["cameras"].reverse()


def _exchange_matrices(doc):
    a, b = doc["cameras"]
    a["P"], b["P"] = b["P"], a["P"]


def test_the_simulated_cameras_have_serials_of_their_own_and_new_calibrations_store_them(stereo_calibration,
                                                                                           top_calibration):
    from fibrobot_core.station.bench import open_bench

    for mode, store, serials in (("dry-fiber", stereo_calibration, ["SIM-WEST", "SIM-EAST"]),
                                 ("wet", top_calibration, ["SIM-TOP"])):
        from fibrobot_core.hardware.profile import builtin_profile

        bench = open_bench(builtin_profile(mode), zoom=2.0)
        try:
            assert [c.serial for c in bench.cameras] == serials
            assert all(c.model == "simulated Manta G-504B" for c in bench.cameras)
            assert [c.serial for c in bench.identity().cameras] == serials
        finally:
            bench.close()
        for path in store.glob("*.json"):  # made by another bench: the same simulated camera, the same serial
            cal = load_calibration(path)
            assert [(c.name, c.serial) for c in cal.identities] == list(zip(cal.camera_names, serials))
            if len(serials) == 2:  # (docs/calibration.md quotes it) camera 2 some 44 mm east of camera 1
                assert 40_000 < east_of_first_um(cal.document, cal.matrices) < 50_000


@pytest.mark.parametrize("edit, message", [(_exchange_entries, "camera 1 and camera 2 exchanged"),
                                           (_exchange_matrices, "camera 1 east of camera 2")])
def test_a_store_with_the_cameras_exchanged_is_refused_and_no_cycle_runs(stereo_calibration, tmp_path, edit,
                                                                         message):
    """The issue's case: with the cameras exchanged a cycle drove N's jaw 0.78 µm below the glass."""
    from fibrobot_core.station.station import Station

    swapped = edited_store(stereo_calibration, tmp_path / "swapped", edit)
    with pytest.raises(BadInputError, match=message) as err:
        Station("dry-fiber", calibration=swapped)  # refused while opening: there is no station to cycle
    assert "recalibrate" in str(err.value) and "swapped" in str(err.value) and "\n" not in str(err.value)
    # on an open station, the file is refused as the one to use, the calibrations in use are kept
    station = Station("dry-fiber", calibration=stereo_calibration)
    try:
        before, in_use = station.positions(), dict(station.calibrations)
        n_file = next(swapped.glob("*_N_*.json"))
        with pytest.raises(BadInputError, match=message):
            station.use_calibration(n_file)
        assert station.calibrations == in_use and station.positions() == before  # nothing moved
    finally:
        station.close()


def test_an_older_store_without_serials_opens_the_simulated_rig_with_a_warning(stereo_calibration, tmp_path):
    from fibrobot_core.station.events import StationEvents
    from fibrobot_core.station.station import Station

    def strip(doc):
        for cam in doc["cameras"]:
            del cam["serial"], cam["model"]

    older = edited_store(stereo_calibration, tmp_path / "older", strip)
    said = []
    events = StationEvents()
    events.status.connect(said.append)
    station = Station("dry-fiber", calibration=older, events=events)
    try:
        assert station.frames is not None and sorted(station.calibrations) == ["N", "S", "W"]
        warned = [s for s in said if "records no camera serial numbers" in s]
        assert len(warned) == 3 and all("accepted on the simulated rig; recalibrate" in s for s in warned)
    finally:
        station.close()


def test_a_damaged_file_in_the_store_is_refused_never_passed_over(stereo_calibration, tmp_path):
    from fibrobot_core.station.station import Station

    store = edited_store(stereo_calibration, tmp_path / "store", lambda doc: None)
    newest_n = sorted(store.glob("*_N_*.json"))[-1]
    newest_n.write_text(newest_n.read_text(encoding="utf-8")[:200], encoding="utf-8")  # cut short
    with pytest.raises(BadInputError, match=newest_n.name + ".*corrupt.*move it out of"):
        Station("dry-fiber", calibration=store)


@pytest.fixture
def real_rig_profile(tmp_path):
    """Fibrobot II's profile naming real devices: the simulator's controllers over TCP, the cameras
    replaying a real image as the recorded cameras with serial numbers A1 and B2."""
    from fibrobot_core.clock import RealClock
    from fibrobot_core.sim.mcs_simulator import default_unit
    from fibrobot_core.sim.tcp_server import McsTcpServer
    from tests.conftest import SAMPLE_IMAGE, write_real_profile

    servers = [McsTcpServer(default_unit(unit, RealClock())) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    profile = write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                                 f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"\nserial = "SERIAL"')
    text = profile.read_text(encoding="utf-8")
    profile.write_text(text.replace('"SERIAL"', '"A1"', 1).replace('"SERIAL"', '"B2"', 1), encoding="utf-8")
    yield profile
    for s in servers:
        s.shutdown()
        s.server_close()


@pytest.mark.slow  # controllers over TCP, ~5 s
def test_on_a_real_rig_an_older_store_or_other_cameras_are_refused(stereo_calibration, tmp_path, real_rig_profile):
    from fibrobot_core.station.station import Station

    def strip(doc):
        for cam in doc["cameras"]:
            del cam["serial"], cam["model"]

    older = edited_store(stereo_calibration, tmp_path / "older", strip)
    with pytest.raises(BadInputError, match="records no camera serial numbers.*recalibrate"):
        Station("dry-fiber", profile=real_rig_profile, calibration=older)
    with pytest.raises(BadInputError, match=r"made with other cameras \(camera 1 = serial SIM-WEST, camera 2 = "
                                            r"serial SIM-EAST\); on this rig camera 1 = A1, camera 2 = B2"):
        Station("dry-fiber", profile=real_rig_profile, calibration=stereo_calibration)
