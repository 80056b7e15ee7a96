"""Pictures of the window: ``grab_window`` (as a person sees it), and the ``--screenshot`` driver
(the demo, the picture, then quit; exit 1 when the rig cannot open)."""

from __future__ import annotations

import sys


def grab_window(widget, *, from_screen: bool = True):
    """The widget as a person sees it.  On a display (``from_screen``): the screen's pixels (the 3D
    view draws with OpenGL, which a widget grab does not see) -- with whatever lies over the window.
    Offscreen, or not ``from_screen``: Qt's own drawing of the widget, with the 3D view's rendering
    painted in where it sits (no menu, no dialog over it)."""
    from PySide6.QtGui import QGuiApplication, QImage, QPainter

    if from_screen and QGuiApplication.platformName() != "offscreen":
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


class Screenshot:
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
                elif demo == "detect":
                    QTimer.singleShot(1500, window.controls.detect_button.click)
                elif demo == "calibration":
                    QTimer.singleShot(1000, self.calibrate)
                elif after_s is None:
                    QTimer.singleShot(5000, self.shoot)

            @Slot(str)
            def open_failed(self, why):
                """The rig did not open: no picture to wait for (exit 1)."""
                print(f"fibrobot: error: the rig did not open: {why}", file=sys.stderr)
                self.shot = True
                QTimer.singleShot(200, window.close)
                QTimer.singleShot(400, QApplication.instance().quit)

            @Slot(str, int, int)
            def step(self, name, *_):
                if demo == "grasp" and after_s is None and name in ("lift", "pull"):
                    QTimer.singleShot(1500, self.shoot)

            @Slot(object, float)
            def detected(self, *_):
                if demo == "detect" and after_s is None:
                    QTimer.singleShot(1500, self.shoot)  # (the 3D view drawn)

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
                    save_png(grab_window(target), path)  # (through the one atomic writer)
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
        session.open_failed.connect(shooter.open_failed)
        session.step.connect(shooter.step)
        session.detection.connect(shooter.detected)
        session.finished.connect(shooter.finished)
        return shooter
