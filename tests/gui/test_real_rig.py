"""The application on a rig profile naming real devices: the controllers are the simulator served
over TCP (the real driver code, over a socket as over a serial line), the cameras replay a real
image, there are no zoom optics, and the clock is the wall clock."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import RealClock
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from fibrobot_core.station.bench import open_bench
from tests.conftest import SAMPLE_IMAGE, write_real_profile


def _served(tmp_path, *, referenced: bool):
    servers = [McsTcpServer(default_unit(unit, RealClock(), referenced=referenced)) for unit in (0, 1)]
    for s in servers:
        s.start_in_thread()
    return servers, write_real_profile(tmp_path, (servers[0].url, servers[1].url),
                                       f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"')


def _shut(servers) -> None:
    for s in servers:
        s.shutdown()
        s.server_close()


@pytest.fixture
def real_profile(tmp_path):
    """Controllers referenced earlier (a real MCS keeps its reference while it stays powered)."""
    servers, profile = _served(tmp_path, referenced=True)
    yield profile
    _shut(servers)


@pytest.fixture
def powered_up_profile(tmp_path):
    """Controllers just powered up: every position unknown."""
    servers, profile = _served(tmp_path, referenced=False)
    yield profile
    _shut(servers)


def _open(qtbot, catch, tmp_path, profile, calibration=None):
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    session = RigSession(mode="dry-fiber", calibration=calibration, live_hz=5.0, profile=profile)
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    w.show()
    with catch(session.opened, 30000) as got:
        session.start()
    return w, got.args


def test_uncalibrated_the_window_opens_on_the_devices_moves_nothing_and_says_to_calibrate(
        qtbot, catch, tmp_path, real_profile):
    bench = open_bench(real_profile)  # what the controllers say before the application opens
    before = bench.rig.positions()
    bench.close()
    w, (state,) = _open(qtbot, catch, tmp_path, real_profile)
    frames, shape = state.frames, state.image_shape
    try:
        auto = w.session.station
        assert frames is None and auto.missing == ["N", "S"] and not auto.bench.simulated
        assert tuple(shape[:2]) == (1028, 1228)  # the replayed image
        qtbot.waitUntil(lambda: all(v._last is not None for v in w.views), timeout=10000)  # live view
        assert not w.controls.auto_button.isEnabled() and not w.controls.detect_button.isEnabled()
        assert "not calibrated" in w.controls.outcome.text() and "Calibrate" in w.controls.auto_button.toolTip()
        qtbot.waitUntil(lambda: w.positions.rowCount() > 10, timeout=10000)
        after = auto.bench.rig.positions()
        assert all(abs(after[k] - before[k]) < 1e-6 for k in before)  # a real rig does not move by itself
        # a jog goes to the controller through the limits; one beyond them is refused, named
        with catch(w.session.error, 10000) as errors:
            w.session.jog("stage.x", 50_000.0)
        assert "stage.x" in errors.args[0] and "soft limits" in errors.args[0]
        with catch(w.session.positions, 10000):
            w.session.jog("stage.x", 200.0)
        qtbot.waitUntil(lambda: abs(auto.bench.rig.positions()["stage.x"] - before["stage.x"] - 200.0) < 1.0,
                        timeout=10000)
        # Auto-grasp asked anyway (e.g. by a script) is refused with what to do
        with catch(w.session.refused, 10000) as refused:
            w.session.autograsp()
        assert "not calibrated" in refused.args[0] and "Calibrate" in refused.args[0]
    finally:
        w.close()
    assert not w.session.thread.isRunning()


def test_calibrated_cycles_are_offered_and_still_nothing_moves_at_opening(qtbot, catch, tmp_path, real_profile,
                                                                          stereo_calibration):
    w, (state,) = _open(qtbot, catch, tmp_path, real_profile, calibration=stereo_calibration)
    frames = state.frames
    try:
        assert frames is not None and "N" in frames and "S" in frames
        assert w.controls.auto_button.isEnabled() and w.controls.detect_button.isEnabled()
        assert not w.session.station._at_ready  # the grippers go to ready when the first cycle starts
    finally:
        w.close()


def test_unreachable_devices_are_named_in_the_window_and_reconnect_tries_again(qtbot, catch, tmp_path):
    profile = write_real_profile(tmp_path, ("socket://127.0.0.1:9", "socket://127.0.0.1:10"),
                                 f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"')
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    session = RigSession(mode="dry-fiber", profile=profile)
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    w.show()
    try:
        with catch(session.error, 30000) as got:
            session.start()
        assert "127.0.0.1:9" in got.args[0] and "Traceback" not in got.args[0]
        assert not w.controls.auto_button.isEnabled()
        with catch(session.error, 30000) as again:
            session.reconnect()  # the rig did not open: Reconnect opens it again (and says why not)
        assert "127.0.0.1:9" in again.args[0]
    finally:
        w.close()


def test_powered_up_the_window_says_to_reference_and_rig_reference_makes_the_positions_known(
        qtbot, catch, tmp_path, powered_up_profile):
    w, (state,) = _open(qtbot, catch, tmp_path, powered_up_profile)
    try:
        assert len(state.unreferenced) == 15  # every axis of both controllers
        qtbot.waitUntil(lambda: w.positions.rowCount() > 10, timeout=10000)
        shown = {w.positions.item(i, 0).text(): w.positions.item(i, 1).text() for i in range(w.positions.rowCount())}
        assert shown["N.x"] == "not referenced"  # it reads 0 wherever it stands: not a position
        assert not w.controls.auto_button.isEnabled() and "Reference" in w.controls.auto_button.toolTip()
        with catch(w.session.error, 10000) as errors:  # a jog cannot be made on an unknown position
            w.session.jog("N.x", 100.0)
        assert "N.x" in errors.args[0] and "reference" in errors.args[0]
        titles = [a.text() for a in w.reference_menu.actions()]
        assert titles and titles[0].startswith("mcs0 (N.x, N.y, N.z")  # Rig > Reference one controller
        with catch(w.session.opened, 60000) as opened:
            assert w.reference("mcs0", confirm=False)  # the manipulators' controller only: wall-clock motion
        after = opened.args[0]
        assert set(after.unreferenced) == {n for c, axes in after.controllers if c == "mcs1" for n in axes}
        qtbot.waitUntil(lambda: "referencing N.z, S.z, W.z (1 of 2)" in w.log.toPlainText(), timeout=5000)
        with catch(w.session.positions, 10000):
            w.session.jog("N.x", 100.0)
        qtbot.waitUntil(lambda: abs(w.session.station.positions()["N.x"] - 100.0) < 1.0, timeout=10000)
        qtbot.waitUntil(lambda: any(w.positions.item(i, 0).text() == "N.x" and w.positions.item(i, 1).text() == "100.00"
                                    for i in range(w.positions.rowCount())), timeout=10000)
    finally:
        w.close()


def test_the_devices_panel_shows_each_camera_s_stale_and_dropped_frames(qtbot, catch, tmp_path, real_profile):
    w, _state = _open(qtbot, catch, tmp_path, real_profile)
    try:
        qtbot.waitUntil(lambda: "dropped frames" in w.devices.connection.text(), timeout=10000)
        text = w.devices.connection.text()
        assert "controllers: mcs0 connected" in text
        assert "camera 1: 0 stale, 0 dropped frames" in text and "camera 2: 0 stale" in text
    finally:
        w.close()
