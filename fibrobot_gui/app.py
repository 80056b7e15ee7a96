"""``fibrobot`` with no arguments (or ``fibrobot gui``): the operator application on the simulated rig."""

from __future__ import annotations

import os
import sys

from fibrobot_gui.screenshot import Screenshot


def collect_on_ui_thread():
    """Python's cyclic garbage collected on the UI thread only, on a timer (pyqtgraph's collector).
    Left automatic, the collector runs on whichever thread allocates: on the rig's worker thread it
    met widgets left in reference cycles and destroyed them there, deadlocking with the UI thread
    (Qt widgets must die on the UI thread)."""
    from pyqtgraph.util.garbage_collector import GarbageCollector

    # and the UI thread gets the interpreter back sooner from the threads computing beside it
    # (Python's default hands it over every 5 ms; drawing a frame needs it many times)
    sys.setswitchinterval(0.001)
    return GarbageCollector(interval=0.5)


def freeze_what_start_made() -> None:
    """Once the rig is open: what the imports and the start made is kept out of later garbage
    collections (gc.freeze), so a full collection on the UI thread walks only what came since."""
    import gc

    gc.collect()
    gc.freeze()


def _UiThreadFreezer():
    from PySide6.QtCore import QObject, Slot

    class Freezer(QObject):
        @Slot(object)
        def opened(self, *_):
            freeze_what_start_made()
    return Freezer()


def quick_calibration():
    """The first start on the simulated rig is calibrated with a smaller grid (about 15 s instead
    of 60), kept in the rig's calibration store for the next start."""
    from fibrobot_core.calibration.run import CalibrationSettings

    return CalibrationSettings(grid=(4, 4, 3), validation=(4, 4, 2))  # the rotary axis as usual: -30..30 by 5


HEADLESS_PLATFORMS = ("offscreen", "minimal", "vnc", "linuxfb", "eglfs", "vkkhrdisplay")


def no_display(screenshot: bool) -> str | None:
    """Why the window cannot open here -- Linux with neither DISPLAY nor WAYLAND_DISPLAY, and Qt not
    asked for a headless platform -- said before Qt would abort on it; None: it can.  A screenshot
    needs no display: it is then taken offscreen (the environment set for it)."""
    if not sys.platform.startswith("linux"):
        return None
    if os.environ.get("QT_QPA_PLATFORM", "").split(":")[0] in HEADLESS_PLATFORMS:
        return None
    display = os.environ.get("DISPLAY", "")
    if os.environ.get("WAYLAND_DISPLAY") or (display and _x_server_answers(display)):
        return None
    if screenshot:
        os.environ["QT_QPA_PLATFORM"] = "offscreen"
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")  # (VTK drawn by OSMesa)
        return None
    if display:
        return (f"no X server answers on DISPLAY={display}: start one there or set DISPLAY to the desktop's "
                "(e.g. DISPLAY=:0); without a display, fibrobot --screenshot OUT.png saves a picture of the "
                "window offscreen")
    return ("no display to open the window on (neither DISPLAY nor WAYLAND_DISPLAY is set): start it from "
            "the desktop or set DISPLAY (e.g. DISPLAY=:0); without a display, fibrobot --screenshot OUT.png "
            "saves a picture of the window offscreen")


def _x_server_answers(display: str) -> bool:
    """Whether a local X display (``:N`` or ``:N.S``) has a server listening (its abstract or file
    socket); a remote one (``host:N``) is taken as given -- Qt will say if it is not there."""
    import socket

    if not display.startswith(":"):
        return True
    number = display[1:].split(".")[0]
    if not number.isdigit():
        return True
    for address in (f"\0/tmp/.X11-unix/X{number}", f"/tmp/.X11-unix/X{number}"):
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(1.0)
            try:
                sock.connect(address)
                return True
            except OSError:
                continue
    return False


def run_app(argv: list[str] | None = None, *, mode: str = "dry-fiber", calibration=None, seed: int = 0,
            screenshot: str | None = None, quit_after_s: float | None = None, after_s: float | None = None,
            demo: str | None = None, rig: str | None = None, fast_sim: bool = False, data_dir=None,
            window_size: tuple[int, int] | None = None, bring_up: bool = False, run_params=None) -> int:
    try:
        from PySide6.QtCore import QTimer
        from PySide6.QtWidgets import QApplication
    except ImportError:
        print("fibrobot: error: the application needs the GUI packages: pip install -e \".[gui]\"", file=sys.stderr)
        return 2
    problem = None if QApplication.instance() is not None else no_display(bool(screenshot))
    if problem:
        print(f"fibrobot: error: {problem}", file=sys.stderr)
        return 2
    from fibrobot_core.hardware.profile import builtin_profile, load_profile
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    app = QApplication.instance() or QApplication(argv or sys.argv[:1])
    collector = collect_on_ui_thread()  # noqa: F841 (its timer lives as long as the application)
    from fibrobot_core.errors import FibrobotError

    try:
        profile = load_profile(rig or builtin_profile(mode))
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return 2
    session = RigSession(mode=mode, calibration=calibration, seed=seed, data=DataDir.chosen(data_dir),
                         # the simulated rig's first start: a smaller grid; a real rig: the full one
                         calibration_settings=quick_calibration() if profile.simulated else None,
                         profile=profile, fast_sim=fast_sim, bring_up=bring_up, run_params=run_params)
    window = MainWindow(session, remember_layout=not screenshot)  # screenshots: the default 1600 x 1000 layout
    if window_size is not None:
        window.resize(*window_size)
    window.show()
    shooter = None
    window._freezer = _UiThreadFreezer()  # the session's signal comes from its worker thread: a slot here
    session.opened.connect(window._freezer.opened)
    if screenshot:  # connected before the session starts: its "opened" is not missed
        shooter = Screenshot(window, session, screenshot, after_s=after_s, demo=demo)
        window._shooter = shooter
    session.start()
    if quit_after_s:
        QTimer.singleShot(int(quit_after_s * 1000), window.close)
    code = app.exec()
    if shooter is not None and not shooter.ok:
        print(f"fibrobot: error: no screenshot was saved to {screenshot} (see the messages above)", file=sys.stderr)
        return 1
    return code
