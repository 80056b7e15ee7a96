"""``fibrobot`` with no arguments (or ``fibrobot gui``): the operator application on the simulated rig."""

from __future__ import annotations

import sys


def grab_window(widget):
    """The widget as a person sees it.  On a display: the screen's pixels (the 3D view draws with
    OpenGL, which a widget grab does not see).  Offscreen: the widget grab, with the 3D view's
    own rendering painted in where it sits."""
    from PySide6.QtGui import QGuiApplication, QImage, QPainter

    if QGuiApplication.platformName() != "offscreen":
        shot = widget.screen().grabWindow(widget.winId())
        if not shot.isNull():
            return shot
    shot = widget.grab()
    view = getattr(widget, "view3d", None)
    if view is not None and getattr(view, "available", False) and view.isVisible() \
            and widget.isAncestorOf(view.vtk_widget):
        import numpy as np
        import vtk
        from vtkmodules.util.numpy_support import vtk_to_numpy

        view.window.Render()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(view.window)
        grab.ReadFrontBufferOff()
        grab.Update()
        img = grab.GetOutput()
        w, h, _ = img.GetDimensions()
        rgb = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[::-1, :, :3]
        rgb = np.ascontiguousarray(rgb)
        qimg = QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888)
        target = view.vtk_widget
        corner = target.mapTo(widget, target.rect().topLeft())
        painter = QPainter(shot)
        painter.drawImage(corner, qimg.scaled(target.width(), target.height()))
        painter.end()
    return shot


class _Screenshot:
    """``--screenshot``: once the rig is open, the demo (an auto-grasp, or the calibration wizard
    driven to its results page), then the picture after ``after_s`` seconds of running (or, without
    it, at the demo's moment: the grippers closing on the fiber, the wizard's results shown), then
    the application quits with 0.  The driver's slots are methods of a QObject on the UI thread, so
    the session's signals (emitted on the worker thread) are delivered here, queued."""

    def __new__(cls, window, session, path, *, after_s=None, demo=None):
        from PySide6.QtCore import QObject, QTimer, Slot
        from PySide6.QtWidgets import QApplication

        class Shooter(QObject):
            wizard = None
            shot = False

            @Slot(object)
            def opened(self, *_):
                if after_s is not None:
                    QTimer.singleShot(int(after_s * 1000), self.shoot)
                if demo == "grasp":
                    QTimer.singleShot(1500, window.controls.auto_button.click)
                elif demo == "calibration":
                    QTimer.singleShot(1000, self.calibrate)
                elif after_s is None:
                    QTimer.singleShot(5000, self.shoot)

            @Slot(str, int, int)
            def step(self, name, *_):
                if demo == "grasp" and after_s is None and name in ("lift", "pull"):
                    QTimer.singleShot(1500, self.shoot)

            @Slot(object)
            def finished(self, *_):
                if demo == "grasp" and after_s is None:
                    QTimer.singleShot(500, self.shoot)  # (a cycle without a lift: its outcome shown)

            @Slot()
            def calibrate(self):
                self.wizard = window.calibrate()
                self.poll = QTimer(self)
                self.poll.timeout.connect(self.drive)
                self.poll.start(250)

            @Slot()
            def drive(self):
                """Next on every page that is complete, up to the results."""
                w = self.wizard
                if w is None:
                    return
                results = getattr(w, "result_page", None)
                if w.currentPage() is results:
                    self.poll.stop()
                    if after_s is None:
                        QTimer.singleShot(1000, self.shoot)
                    return
                page = w.currentPage()
                if page is not None and page.isComplete() and not getattr(page, "running", False):
                    w.next()

            @Slot()
            def shoot(self):
                if self.shot:
                    return
                self.shot = True
                target = self.wizard if demo == "calibration" and self.wizard is not None else window
                from fibrobot_gui.image_files import save_png

                try:
                    save_png(grab_window(target), path)
                    ok, why = True, ""
                except OSError as exc:
                    ok, why = False, f": {exc.strerror or exc}"
                print(f"screenshot {'saved to' if ok else 'NOT saved to'} {path}{why}", file=sys.stderr)
                self.ok = ok
                QTimer.singleShot(200, window.close)
                QTimer.singleShot(400, QApplication.instance().quit)

        shooter = Shooter(window)
        shooter.ok = False
        if demo == "grasp" and after_s is None:
            def hold(name, *_):  # on the worker thread, in the cycle: held there at once
                if name in ("lift", "pull"):
                    session.control.pause()  # the jaws closed on the fiber (the simulator's virtual clock
            session.events.step.connect(hold)  # runs faster than the eye): the cycle waits for the picture
        session.opened.connect(shooter.opened)
        session.step.connect(shooter.step)
        session.finished.connect(shooter.finished)
        return shooter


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


def run_app(argv: list[str] | None = None, *, mode: str = "dry-fiber", calibration=None, seed: int = 0,
            screenshot: str | None = None, quit_after_s: float | None = None, after_s: float | None = None,
            demo: str | None = None, rig: str | None = None, fast_sim: bool = False, data_dir=None) -> int:
    try:
        from PySide6.QtCore import QTimer
        from PySide6.QtWidgets import QApplication
    except ImportError:
        print("fibrobot: error: the application needs the GUI packages: pip install -e \".[gui]\"", file=sys.stderr)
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
                         profile=profile, fast_sim=fast_sim)
    window = MainWindow(session, remember_layout=not screenshot)  # screenshots: the default 1600 x 1000 layout
    window.show()
    shooter = None
    window._freezer = _UiThreadFreezer()  # the session's signal comes from its worker thread: a slot here
    session.opened.connect(window._freezer.opened)
    if screenshot:  # connected before the session starts: its "opened" is not missed
        shooter = _Screenshot(window, session, screenshot, after_s=after_s, demo=demo)
        window._shooter = shooter
    session.start()
    if quit_after_s:
        QTimer.singleShot(int(quit_after_s * 1000), window.close)
    code = app.exec()
    if shooter is not None and not shooter.ok:
        print(f"fibrobot: error: no screenshot was saved to {screenshot} (see the messages above)", file=sys.stderr)
        return 1
    return code
