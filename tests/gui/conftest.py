"""The GUI offscreen: Qt's offscreen platform, VTK through OSMesa (set here, for
tests only: a normal start uses the desktop's OpenGL)."""

from __future__ import annotations

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")

import pytest  # noqa: E402

pytest.importorskip("PySide6")
pytest.importorskip("pytestqt")


@pytest.fixture(scope="package", autouse=True)
def _garbage_collected_on_the_ui_thread():
    """As the application does (fibrobot_gui.app.collect_on_ui_thread): no automatic collection,
    which could run on a worker thread and destroy widgets there (a deadlock with the UI thread)."""
    import gc

    gc.collect()
    gc.disable()
    yield
    gc.collect()
    gc.enable()


@pytest.fixture(autouse=True)
def _collect_after_each_test(_garbage_collected_on_the_ui_thread):
    yield
    import gc

    gc.collect()  # here, on the UI thread: the test's windows and wizards with their cycles


class _Catcher:
    """Waits for a signal the session's worker thread emits. pytest-qt's ``waitSignal`` connects a
    plain callable, which PySide6 wraps in a receiver it deletes on disconnect while a queued
    emission may still be pending: a use-after-free (CI's segmentation fault). This receiver is a
    QObject living on the UI thread, kept alive until the test ends and never disconnected."""

    def __new__(cls, qtbot, signal):
        from PySide6.QtCore import QObject

        class Catcher(QObject):
            def __init__(self):
                super().__init__()
                self.seen: list[tuple] = []

            def hit(self, *args):
                self.seen.append(args)

            def wait(self, timeout_ms: int = 10000, after: int = 0):
                """The arguments of the first emission after ``after`` emissions."""
                qtbot.waitUntil(lambda: len(self.seen) > after, timeout=timeout_ms)
                return self.seen[after]

        catcher = Catcher()
        signal.connect(catcher.hit)
        return catcher


@pytest.fixture
def catch(qtbot):
    """``with catch(session.finished, 60000) as got: ...`` then ``got.args``: like qtbot.waitSignal,
    safe for signals from other threads."""
    import contextlib

    kept = []

    @contextlib.contextmanager
    def waiting(signal, timeout_ms=10000):
        catcher = _Catcher(qtbot, signal)
        kept.append(catcher)

        class Got:
            args: list = []

        got = Got()
        yield got
        got.args = list(catcher.wait(timeout_ms))

    yield waiting
    kept.clear()


@pytest.fixture
def idle_window(qtbot, tmp_path):
    """The main window on a session that is not started (no rig: the results, the histograms and the log)."""
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    session = RigSession(mode="dry-fiber", data=DataDir(tmp_path / "data"))
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    yield w
    w.close()


@pytest.fixture
def open_window(qtbot, stereo_calibration, catch):
    """``open_window(seed=..., **session options)``: the main window on the calibrated simulated rig,
    started; closed at the end of the test (its worker thread must have ended)."""
    opened = []

    def make(seed: int, **options):
        from fibrobot_gui.main_window import MainWindow
        from fibrobot_gui.session import RigSession

        options.setdefault("fast_sim", True)  # cycles as fast as they compute (the pacing has its own test)
        options.setdefault("mode", "dry-fiber")
        session = RigSession(calibration=stereo_calibration, seed=seed, live_hz=5.0, **options)
        w = MainWindow(session, remember_layout=False)
        qtbot.addWidget(w)
        w.show()
        with catch(session.opened, 60000):
            session.start()
        opened.append(w)
        return w
    yield make
    for w in opened:
        w.close()
        assert not w.session.thread.isRunning()  # the worker thread ended with the window
