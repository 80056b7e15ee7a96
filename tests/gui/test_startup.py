"""Start-up and busy states (issue 18): without a display one line and exit 2; a screenshot whose rig
cannot open exits 1; while the rig opens the control panel says what it does (not "idle"); a busy
indicator for every action over 300 ms; keyboard jogging wherever the main window has the focus;
Save screenshot never captures its own dialog."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time

import pytest
from PySide6.QtCore import QObject, Qt, Slot
from PySide6.QtWidgets import QApplication

from tests.conftest import SAMPLE_IMAGE, write_real_profile


def _fibrobot(args, env_changes: dict, cwd, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    env.update(env_changes)
    return subprocess.run([sys.executable, "-m", "fibrobot_gui.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.mark.slow
def test_without_a_display_fibrobot_says_so_in_one_line_and_exits_2(tmp_path):
    proc = _fibrobot(["--sim"], {}, tmp_path)
    assert proc.returncode == 2, proc.stderr[-1500:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("fibrobot: error: no display") and "DISPLAY" in lines[0]
    assert "--screenshot" in lines[0] and "libxcb" not in proc.stderr


def test_a_display_no_x_server_answers_on_is_said_in_one_line(tmp_path):
    proc = _fibrobot(["--sim"], {"DISPLAY": ":97"}, tmp_path)  # (no server there: Qt would abort, blaming xcb)
    assert proc.returncode == 2, proc.stderr[-1500:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no X server answers on DISPLAY=:97" in lines[0], proc.stderr
    assert "libxcb" not in proc.stderr


@pytest.mark.slow
def test_a_screenshot_exits_1_when_the_rig_cannot_open(tmp_path):
    """Both controllers' ports refuse the connection: the rig does not open, the picture is not
    waited for."""
    ports = []
    for _ in range(2):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        ports.append(s.getsockname()[1])
        s.close()  # nothing listens there now
    profile = write_real_profile(tmp_path, tuple(f"socket://127.0.0.1:{p}" for p in ports),
                                 f'source = "replay"\npath = "{SAMPLE_IMAGE.as_posix()}"')
    out = tmp_path / "shot.png"
    proc = _fibrobot(["--rig", str(profile), "--screenshot", str(out)],
                     {"QT_QPA_PLATFORM": "offscreen", "VTK_DEFAULT_OPENGL_WINDOW": "vtkOSOpenGLRenderWindow"},
                     tmp_path, timeout_s=180.0)
    assert proc.returncode == 1, proc.stderr[-1500:]
    assert "the rig did not open" in proc.stderr and not out.exists()
    assert "Traceback" not in proc.stderr


class _Sampler(QObject):
    """The control panel's step label, as the operator sees it each time the session says something."""

    def __init__(self, window):
        super().__init__()
        self.window, self.seen = window, []

    @Slot(str)
    def status(self, _text):
        if self.window.session.state is None:  # (the rig not open yet)
            self.seen.append((self.window.controls.step_label.text(), self.window.busy.isVisible()))


@pytest.mark.slow
def test_while_the_rig_opens_the_panel_says_what_it_does(qtbot, stereo_calibration, monkeypatch, catch):
    """The analysis' kernels are prepared first (held here): the panel says so, the busy indicator is
    on; once open, the panel is idle and the indicator off."""
    import fibrobot_gui.session as session_module
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    release = threading.Event()
    real_warm_up = session_module.warm_up_kernels

    def held_warm_up():
        release.wait(30)
        return real_warm_up()
    monkeypatch.setattr(session_module, "warm_up_kernels", held_warm_up)
    session = RigSession(mode="dry-fiber", calibration=stereo_calibration, seed=183, live_hz=5.0, fast_sim=True)
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    w.show()
    assert w.controls.step_label.text() != "idle"
    session.start()
    qtbot.waitUntil(lambda: "preparing the analysis" in w.controls.step_label.text(), timeout=10000)
    qtbot.waitUntil(lambda: w.busy.isVisible(), timeout=5000)
    assert "opening the rig" in w.busy.label.text()
    with catch(session.opened, 60000):
        release.set()
    qtbot.waitUntil(lambda: not w.busy.isVisible(), timeout=20000)
    assert w.controls.step_label.text() == "idle"
    w.close()


@pytest.mark.slow
def test_the_first_starts_calibration_is_said_in_the_panel_not_idle(qtbot, tmp_path, catch):
    """No stored calibration: the simulated rig calibrates itself on opening (a small grid here); the
    control panel says so over the still-dark views, and is idle only once the rig is open."""
    from fibrobot_core.calibration.run import CalibrationSettings
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    tiny = CalibrationSettings(grid=(3, 3, 2), validation=(2, 2, 2), rotary_angles_deg=(-15.0, -5.0, 5.0, 15.0))
    session = RigSession(mode="dry-fiber", data=DataDir(tmp_path / "data"), seed=184, live_hz=5.0, fast_sim=True,
                         calibration_settings=tiny)
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    sampler = _Sampler(w)
    session.status.connect(sampler.status)
    w.show()
    with catch(session.opened, 240000):
        session.start()
    shown = [text for text, _busy in sampler.seen]
    assert any(text.startswith("calibrating N on the simulated rig") for text in shown), shown
    assert "idle" not in shown  # never "idle" while the rig opens
    assert any(busy for _text, busy in sampler.seen[1:])  # the busy indicator on through the calibration
    qtbot.waitUntil(lambda: w.controls.step_label.text() == "idle", timeout=10000)
    w.close()


@pytest.fixture
def window(open_window):
    return open_window(185)


@pytest.mark.slow
def test_a_busy_indicator_shows_for_an_action_over_300_ms_and_not_for_a_quick_one(window, qtbot, catch,
                                                                                   monkeypatch):
    busy = window.busy
    qtbot.waitUntil(lambda: not busy.isVisible(), timeout=20000)
    busy.shown_for.clear()
    with catch(window.session.positions, 10000):
        window.session.call(lambda: time.sleep(0.05), "a quick look")
        window.session.call(window.session.station.report_devices, "reporting")
    qtbot.wait(500)
    assert busy.shown_for == []  # under 300 ms: never flickered on
    station = window.session.station
    real_detect = station.detect

    def slow_detect(images):  # as on a loaded machine: the detection takes a second
        time.sleep(1.0)
        return real_detect(images)
    monkeypatch.setattr(station, "detect", slow_detect)
    with catch(window.session.detection, 30000):
        window.controls.detect_button.click()
        qtbot.waitUntil(lambda: busy.isVisible(), timeout=5000)
        assert busy.label.text().startswith("detecting")
    qtbot.waitUntil(lambda: not busy.isVisible(), timeout=10000)
    assert busy.shown_for == ["detecting"]


@pytest.mark.slow
def test_keyboard_jogging_works_wherever_the_main_window_has_the_focus(window, qtbot):
    jogs = []

    class Recorder(QObject):
        @Slot(str, float)
        def jog(self, axis, step):
            jogs.append((axis, step))
    recorder = Recorder()
    window.devices.jog.connect(recorder.jog)
    qtbot.waitUntil(lambda: window.devices.axis.count() > 3, timeout=10000)
    window.devices.axis.setCurrentText("N.x")
    window.devices.step.setCurrentText("10")
    window.activateWindow()
    for widget, key, expected in ((window.views[0].plot, Qt.Key.Key_Right, ("N.x", 10.0)),
                                  (window.controls.detect_button, Qt.Key.Key_Up, ("N.y", -10.0)),
                                  (window.devices.table, Qt.Key.Key_PageUp, ("N.z", 10.0))):
        widget.setFocus()
        qtbot.waitUntil(lambda widget=widget: QApplication.focusWidget() is widget, timeout=3000)
        jogs.clear()
        qtbot.keyClick(widget, key)
        assert jogs == [expected], (type(widget).__name__, jogs)
    window.log_filter.setFocus()  # a text field keeps its arrows
    qtbot.waitUntil(lambda: QApplication.focusWidget() is window.log_filter, timeout=3000)
    jogs.clear()
    qtbot.keyClick(window.log_filter, Qt.Key.Key_Left)
    qtbot.keyClick(window.log_filter, Qt.Key.Key_Up)
    assert jogs == []


@pytest.mark.slow
def test_save_screenshot_takes_the_window_before_its_dialog_opens(window, qtbot, tmp_path, monkeypatch):
    from PySide6.QtGui import QScreen
    from PySide6.QtWidgets import QFileDialog, QWidget

    grabs = []
    real_grab = QWidget.grab
    monkeypatch.setattr(QWidget, "grab", lambda self, *a: grabs.append("widget") or real_grab(self, *a))
    real_screen_grab = QScreen.grabWindow
    monkeypatch.setattr(QScreen, "grabWindow", lambda self, *a: grabs.append("screen") or real_screen_grab(self, *a))
    at_dialog = []

    def dialog(*_args, **_kwargs):
        at_dialog.append(list(grabs))
        return str(tmp_path / "shot.png"), "PNG (*.png)"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(dialog))
    window.save_screenshot()
    assert at_dialog == [["widget"]]  # taken before the dialog, from Qt's drawing (no screen pixels over it)
    assert "screen" not in grabs
    assert (tmp_path / "shot.png").stat().st_size > 10000
