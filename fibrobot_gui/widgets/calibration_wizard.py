"""The calibration wizard (QWizard) driving the core's calibration run.

1. choose the manipulator and the zoom (the optics go there before the marker check;
   a calibration at another zoom than the cycles' moves them there once the mode's
   manipulators are all calibrated at it);
2. check that its marker is found in every view (under the calibration light);
3. preview: the grid and the validation cuboid the run will visit, drawn in
   the main window's 3D view (in N's frame if the manipulator is calibrated
   already, else in its own frame, labelled so);
4. run: the jaw through the grid, with progress, the tracked marker drawn as
   it is found, and Cancel;
5. results: per camera the RMS and largest reprojection error, a residual
   plot (every measured position, the rejected ones in red), the validation
   error; rejected points are either accepted (the matrices are solved
   without them) or the whole run is redone (the core re-measures runs, not
   single points) and its result replaces the first;
6. the marker-to-tip offset (against the previous calibration's) and the
   rotary axis; Finish saves to the calibration store, whose history is listed.

The run itself goes on the rig session's worker thread (the UI stays live);
progress comes back as Qt signals to QObjects of the UI thread.

Cancel (and the run page's "Cancel the run") stops the run first, through
the station's stop (every axis at once; the rig then waits for Resume), and
then asks whether to discard it; leaving without saving puts the optics and
lights back as they were when the wizard opened.  Esc is the application's
STOP ALL here too: it never closes the wizard.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWizard,
    QWizardPage,
)

from fibrobot_core.calibration.store import CalibrationStore
from fibrobot_core.errors import FibrobotError
from fibrobot_core.zoom import same_zoom
from fibrobot_gui.widgets.calibration_job import LIVE_FRAME_STEP, CalibrationJob
from fibrobot_gui.widgets.calibration_result_pages import ResultPage, SavePage


def _offscreen() -> bool:
    from PySide6.QtGui import QGuiApplication

    return QGuiApplication.platformName() == "offscreen"


class _ChoosePage(QWizardPage):
    def __init__(self, wizard, names, zoom_now: float | None, zoom_range: tuple[float, float] | None):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Manipulator and zoom")
        self.setSubTitle("Which manipulator to calibrate, at which zoom (a calibration holds for one zoom). "
                         "On the real rig, jog its jaw to the middle of both views first.")
        lay = QVBoxLayout(self)
        self.combo = QComboBox()
        self.combo.addItems(names)
        lay.addWidget(self.combo)
        self.zoom = QDoubleSpinBox()
        self.zoom.setDecimals(2)
        self.zoom.setSuffix(" X")
        self.zoom.setSingleStep(0.1)
        self.zoom_now = zoom_now
        if zoom_now is None:  # no motorized zoom in the profile: the optics' one magnification
            self.zoom.setEnabled(False)
            self.zoom.setSpecialValueText("fixed optics")
        else:
            self.zoom.setRange(*(zoom_range or (zoom_now, zoom_now)))
            self.zoom.setValue(zoom_now)
        row = QHBoxLayout()
        row.addWidget(QLabel("zoom"))
        row.addWidget(self.zoom)
        row.addStretch(1)
        lay.addLayout(row)

    def validatePage(self) -> bool:  # noqa: N802 (Qt's name)
        """A zoom other than the optics' is set before the marker check (queued ahead of it, on the
        rig's thread, which waits until the optics are there)."""
        if self.zoom_now is not None and not same_zoom(self.zoom.value(), self.zoom_now):
            self.wiz.session.set_imaging(zoom=self.zoom.value())
            self.zoom_now = self.zoom.value()
        return True


class _MarkerPage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Marker")
        self.setSubTitle("The jaw's dot grid must be found in every view under the calibration light.")
        lay = QVBoxLayout(self)
        self.result = QLabel("checking…")
        self.result.setWordWrap(True)
        again = QPushButton("Check again")
        again.clicked.connect(self.initializePage)
        lay.addWidget(self.result)
        lay.addWidget(again)
        self.ok = False

    def initializePage(self) -> None:  # noqa: N802 (Qt's name)
        self.ok = False
        self.wiz.plan = None
        self.result.setText("checking…")
        self.completeChanged.emit()
        self.wiz.request_marker.emit(self.wiz.manipulator())

    def show_found(self, found: list) -> None:
        lines = [f"camera {k + 1}: " + ("not found" if p is None else p if isinstance(p, str) else
                                        f"designated dot at ({p[0]:.1f}, {p[1]:.1f}) px") for k, p in enumerate(found)]
        self.ok = bool(found) and all(p is not None and not isinstance(p, str) for p in found) \
            and self.wiz.plan is not None
        self.result.setText("\n".join(lines) + ("" if self.ok else "\n\nMove the jaw into both views and check again."))
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802
        return self.ok


class _PreviewPage(QWizardPage):
    """The planned positions in the main window's 3D view."""

    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Trajectory")
        self.setSubTitle("The positions the jaw will visit, drawn in the main window's 3D view: the calibration "
                         "grid joined in its order (orange) and the validation cuboid (violet).")
        lay = QVBoxLayout(self)
        self.text = QLabel("")
        self.text.setWordWrap(True)
        again = QPushButton("Show it again in the 3D view")
        again.clicked.connect(self.initializePage)
        # the same plan seen from above here too (the wizard may cover the main window)
        self.plot = pg.PlotWidget(title="seen from above")
        self.plot.setAspectLocked(True)
        self.plot.invertY(True)  # y down, as the camera images have it
        self.plot.addLegend(offset=(5, 5))
        for side in ("bottom", "left"):
            self.plot.getAxis(side).enableAutoSIPrefix(False)  # µm, not kµm
        self.grid_item = pg.PlotDataItem([], [], pen=pg.mkPen((255, 140, 25), width=1), symbol="o", symbolSize=6,
                                         symbolPen=None, symbolBrush=(255, 140, 25), name="calibration grid")
        self.validation_item = pg.PlotDataItem([], [], pen=None, symbol="o", symbolSize=4, symbolPen=None,
                                               symbolBrush=(190, 120, 255), name="validation cuboid")
        self.plot.addItem(self.grid_item)
        self.plot.addItem(self.validation_item)
        lay.addWidget(self.text)
        lay.addWidget(again)
        lay.addWidget(self.plot, 1)

    def initializePage(self) -> None:  # noqa: N802
        p = self.wiz.plan
        if p is None:
            self.text.setText("No plan: check the marker again.")
            return
        name = p["manipulator"]
        g, v = p["grid"], p["validation_grid"]
        span = p["span_um"]
        if p["frame"] == "N":
            where = "in N's frame (the 3D view's), placed by the current calibrations"
            label = f"calibration of {name}: planned positions (N's frame, um)"
        else:
            where = (f"in {name}'s own frame: {name} is not calibrated yet, so its frame cannot be placed among "
                     "the others; the 3D view shows the plan alone")
            label = f"calibration of {name}: planned positions in {name}'s OWN frame (um), not placed in the scene"
        zoom = p["zoom"]
        self.text.setText(
            f"{name}: {g[0]} x {g[1]} x {g[2]} = {len(p['grid_um'])} calibration positions over "
            f"{span[0]:.0f} x {span[1]:.0f} x {span[2]:.0f} µm about ("
            + ", ".join(f"{c:.0f}" for c in p["centre_um"]) + f") µm of {name}'s frame"
            + (f" at zoom {zoom:.2f}X" if zoom is not None else "")
            + f", then the validation cuboid: {v[0]} x {v[1]} x {v[2]} = {len(p['validation_um'])} positions "
            f"inside it.\nDrawn {where}.")
        grid, validation = np.asarray(p["grid_um"]), np.asarray(p["validation_um"])
        self.grid_item.setData(grid[:, 0], grid[:, 1])
        self.validation_item.setData(validation[:, 0], validation[:, 1])
        self.plot.setLabel("bottom", f"x ({p['frame']}'s frame)", units="µm")
        self.plot.setLabel("left", f"y ({p['frame']}'s frame)", units="µm")
        view = self.wiz.view3d
        if view is None or not view.available:
            self.text.setText(self.text.text() + "\n(No 3D view: " + (view.reason if view is not None else "none")
                              + ")")
            return
        view.show_trajectory(p["grid_um"], p["validation_um"], label=label, common_frame=p["frame"] == "N")


class _RunPage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Calibration run")
        self.setSubTitle("The jaw moves through the calibration grid, then the validation cuboid; then the tip "
                         "and the rotary axis are measured. Below: each view with the marker as tracked.")
        lay = QVBoxLayout(self)
        self.phase = QLabel("")
        self.phase.setWordWrap(True)
        self.bar = QProgressBar()
        buttons = QHBoxLayout()
        self.cancel = QPushButton("Cancel the run")
        self.cancel.setToolTip("stops the run at once (STOP ALL: the rig then waits for Resume)")
        self.cancel.clicked.connect(self.wiz.stop_run)
        self.again = QPushButton("Run again")
        self.again.clicked.connect(self.start)
        self.again.setEnabled(False)
        buttons.addWidget(self.cancel)
        buttons.addWidget(self.again)
        self.views = pg.GraphicsLayoutWidget()
        self.images, self.track, self.current = [], [], []
        for k in range(len(wizard.session.state.cameras)):
            plot = self.views.addPlot(row=0, col=k, title=f"camera {k + 1}: tracked marker")
            plot.setAspectLocked(True)
            plot.invertY(True)
            img = pg.ImageItem(axisOrder="row-major")
            plot.addItem(img)
            track = {"calibration": pg.ScatterPlotItem(size=5, pen=None, brush=pg.mkBrush(255, 150, 30)),
                     "validation": pg.ScatterPlotItem(size=4, pen=None, brush=pg.mkBrush(190, 120, 255))}
            for item in track.values():
                plot.addItem(item)
            cur = pg.ScatterPlotItem(size=22, symbol="+", pen=pg.mkPen((255, 255, 0), width=2), brush=None)
            plot.addItem(cur)
            self.images.append(img)
            self.track.append(track)
            self.current.append(cur)
        self.tracked_px: list[dict[str, list]] = []  # per camera, per phase: the (u, v) tracked so far
        lay.addWidget(self.phase)
        lay.addWidget(self.bar)
        lay.addLayout(buttons)
        lay.addWidget(self.views, 1)
        self.finished_run = False
        self.running = False

    def initializePage(self) -> None:  # noqa: N802
        self.start()

    def start(self) -> None:
        """A new run (the first, or again): its result replaces any earlier one."""
        if self.running:
            return
        self.running = True
        self.finished_run = False
        self.wiz.result = (None, None)
        self.completeChanged.emit()
        self.wiz.job.cancel.clear()
        self.cancel.setEnabled(True)
        self.again.setEnabled(False)
        self.phase.setText("starting…")
        self.bar.setValue(0)
        self.tracked_px = [{"calibration": [], "validation": []} for _ in self.track]
        for track, cur in zip(self.track, self.current):
            for item in track.values():
                item.setData([], [])
            cur.setData([], [])
        self.wiz.runs_started += 1
        self.wiz.request_run.emit(self.wiz.manipulator())

    def on_progress(self, phase: str, k: int, n: int) -> None:
        self.phase.setText(f"{phase}: {k} of {n}")
        self.bar.setMaximum(max(n, 1))
        self.bar.setValue(k)

    def on_tracked(self, phase: str, index: int, uv: list, images) -> None:
        """The marker as the run found it at its latest position (and, now and then, the views)."""
        if images is not None:
            for img, im in zip(self.images, images):
                img.setImage(im, autoLevels=False, levels=(0, 255 if im.dtype == np.uint8 else 65535))
                h, w = im.shape[:2]
                img.setRect(0, 0, w * LIVE_FRAME_STEP, h * LIVE_FRAME_STEP)
        for k, p in enumerate(uv):
            if k >= len(self.track):
                break
            if p is None:
                self.current[k].setData([], [])
                continue
            pts = self.tracked_px[k].setdefault(phase, [])
            pts.append(p)
            a = np.asarray(pts)
            self.track[k][phase].setData(a[:, 0], a[:, 1])
            self.current[k].setData([p[0]], [p[1]])

    def on_done(self, cal, error) -> None:
        self.running = False
        self.finished_run = cal is not None
        self.cancel.setEnabled(False)
        self.again.setEnabled(True)
        if cal is None:
            self.phase.setText(f"The run stopped: {error}\n\nFix the cause and press Run again, or go back.")
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802
        return self.finished_run


class CalibrationWizard(QWizard):
    request_marker = Signal(str)
    request_run = Signal(str)
    request_remember = Signal()  # the optics and lights as found, kept on the worker
    request_restore = Signal()  # ... and put back

    def __init__(self, session, store_folder, parent=None, *, view3d=None, frames=None,
                 zoom_now: float | None = None, zoom_range: tuple[float, float] | None = None):
        super().__init__(parent)
        self.setWindowTitle("Calibrate a manipulator")
        self.stopped_run = ""
        self.resize(1000, 720)
        self.session, self.store_folder = session, store_folder
        self.view3d, self.frames = view3d, frames
        self.plan = None
        self.runs_started = 0
        self.result = (None, None)
        self.saved_to = None
        self.job = CalibrationJob(session)
        self.job.moveToThread(session.thread)
        self.request_marker.connect(self.job.check_marker, Qt.ConnectionType.QueuedConnection)
        self.request_run.connect(self.job.run, Qt.ConnectionType.QueuedConnection)
        self.request_remember.connect(self.job.remember_imaging, Qt.ConnectionType.QueuedConnection)
        self.request_restore.connect(self.job.restore_imaging, Qt.ConnectionType.QueuedConnection)
        self.request_remember.emit()  # before anything the wizard queues
        names = list(session.state.manipulators)
        self.choose = _ChoosePage(self, names, zoom_now, zoom_range)
        self.marker_page = _MarkerPage(self)
        self.preview_page = _PreviewPage(self)
        self.run_page = _RunPage(self)
        self.result_page = ResultPage(self)
        self.save_page = SavePage(self)
        for p in (self.choose, self.marker_page, self.preview_page, self.run_page, self.result_page,
                  self.save_page):
            self.addPage(p)
        self.job.plan.connect(self._plan)
        self.job.marker.connect(self.marker_page.show_found)
        self.job.progress.connect(self.run_page.on_progress)
        self.job.tracked.connect(self.run_page.on_tracked)
        self.job.done.connect(self._done)

    def manipulator(self) -> str:
        return self.choose.combo.currentText()

    def store(self):
        return CalibrationStore(self.store_folder)

    def _plan(self, plan: dict) -> None:
        self.plan = plan

    def _done(self, cal, error) -> None:
        self.result = (cal, error)
        self.run_page.on_done(cal, error)
        if cal is not None and self.currentPage() is self.run_page:
            self.next()

    def redo(self) -> None:
        """Back to the run page and the whole run again (same grid); its result replaces this one."""
        if self.currentPage() is self.result_page:
            self.back()
        if self.currentPage() is self.run_page:
            self.run_page.start()

    def accept(self) -> None:
        from fibrobot_core.station.calibrating import save_calibration

        cal = self.result[0]
        if cal is not None:
            rejected = self.result_page.rejected()
            if rejected:
                cal.notes.append("accepted by the operator without the rejected points: " + "; ".join(
                    f"{cal.cameras[k].name} " + ", ".join(f"#{i}" for i, _px in pts) for k, pts in rejected.items()))
            try:
                self.saved_to = save_calibration(self.session.station, cal, self.store_folder)
            except (FibrobotError, OSError) as exc:  # the wizard stays open with the result: nothing lost
                self.save_error = f"not saved: {exc}; free the disk or fix the folder's permissions, then Finish again"
                if self.isVisible() and not _offscreen():
                    from PySide6.QtWidgets import QMessageBox

                    QMessageBox.warning(self, "Calibration not saved", self.save_error)
                return
        self._leave()
        super().accept()

    def running(self) -> str:
        """What of the wizard's holds the rig now ("" : nothing)."""
        if self.run_page.running:
            return f"the calibration run of {self.manipulator()} ({self.run_page.phase.text() or 'starting'})"
        return self.job.busy

    def stop_run(self) -> bool:
        """A run or marker check going on is stopped at once, through the station's stop (every axis;
        nothing moves until Resume).  Returns whether one was."""
        what = self.running()
        if not what:
            return False
        self.job.cancel.set()  # (the run also meets the station's stop at its next wait)
        self.session.stop_all()  # (the banner says what it stopped)
        self.stopped_run = what
        return True

    def keyPressEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        """Esc is the application's STOP ALL (its shortcut); it never closes the wizard unasked."""
        if event.matches(QKeySequence.StandardKey.Cancel) or event.key() == Qt.Key.Key_Escape:
            event.accept()
            return
        super().keyPressEvent(event)

    def reject(self) -> None:
        """Cancel or the window's X.  A run going on is stopped first; then, if a run was stopped or
        a finished calibration is not saved yet, a window-modal question (not blocking: the rest of
        the application keeps running) before anything is thrown away."""
        stopped = self.stop_run()
        cal = self.result[0]
        unsaved = cal is not None and self.saved_to is None
        if (stopped or unsaved) and not getattr(self, "_discard", False):
            self._ask_discard(cal, stopped=self.stopped_run if stopped else "")
            return
        self.discard()

    def discard(self) -> None:
        """Leave without saving, unasked (the main window closing): the optics and lights as before."""
        self.job.cancel.set()  # a run going on stops at its next point
        self.request_restore.emit()  # queued after the stopped run on the worker
        self._leave()
        super().reject()

    def _ask_discard(self, cal, stopped: str = "") -> None:
        from PySide6.QtWidgets import QMessageBox

        if stopped:
            text = (f"Stopped {stopped}: every axis stopped, and nothing moves until you press Resume in the "
                    "main window. Discard this calibration and close the wizard (the lights and optics go back "
                    "as they were)?")
        else:
            text = f"The calibration of {cal.manipulator} just made is not saved. Discard it?"
        box = QMessageBox(QMessageBox.Icon.Warning, "Discard the calibration?", text,
                          QMessageBox.StandardButton.Discard | QMessageBox.StandardButton.Cancel, self)
        box.setDefaultButton(QMessageBox.StandardButton.Cancel)  # Enter: keep it
        box.button(QMessageBox.StandardButton.Cancel).setText("Keep the wizard open")
        stop = getattr(self.parentWidget(), "stop_action", None)
        if stop is not None:
            box.addAction(stop)  # Esc is STOP ALL here too, not "keep"

        def answered(button) -> None:
            if box.standardButton(button) == QMessageBox.StandardButton.Discard:
                self._discard = True
                self.discard()
        box.buttonClicked.connect(answered)
        self.discard_question = box
        box.open()

    def _leave(self) -> None:
        if self.view3d is not None:
            self.view3d.clear_trajectory()
