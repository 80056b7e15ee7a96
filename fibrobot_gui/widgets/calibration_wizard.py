"""The calibration wizard (QWizard) driving the core's calibration run.

1. choose the manipulator (the zoom is the optics' current one);
2. check that its marker is found in every view (under the calibration light);
3. run: the jaw through the grid, with progress and Cancel;
4. results: per camera the RMS and largest reprojection error and the points
   rejected, the validation error, the marker-to-tip offset and the rotary
   axis; Finish saves it to the calibration store, whose history is listed.

The run itself goes on the rig session's worker thread (the UI stays live);
progress comes back as Qt signals.
"""

from __future__ import annotations

import threading

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QLabel,
    QListWidget,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWizard,
    QWizardPage,
)


class CalibrationJob(QObject):
    """Runs on the worker thread (``run`` is connected with a queued connection)."""

    progress = Signal(str, int, int)
    marker = Signal(list)  # per camera: (u, v) or None
    done = Signal(object, object)  # ManipulatorCalibration or None, error text or None

    def __init__(self, session):
        super().__init__()
        self.session = session
        self.cancel = threading.Event()

    def check_marker(self, name: str) -> None:
        from fibrobot_core.calibration.marker_tracker import track_marker
        from fibrobot_core.calibration.run import CalibrationRun
        from fibrobot_core.errors import FibrobotError

        auto = self.session.worker.auto
        bench = auto.bench
        rig = bench.rig
        found = []
        try:
            # as the run will: the other manipulators parked, the calibration light on
            centre = bench.simulation.calibration_start(name) if bench.simulated else None
            CalibrationRun(bench, name, self.session.calibration_settings or _default_settings(),
                           centre_um=centre)._prepare()
            if centre is not None:
                for st in rig.manipulators[name].move_to_um(centre):
                    st.wait()
            for cam in bench.cameras:
                r = track_marker(cam.grab().image, bench.profile.marker)
                found.append(None if r is None else [float(r.designated_px[0]), float(r.designated_px[1])])
        except FibrobotError as exc:
            found = [f"{exc}"]
        finally:
            rig.calibration_light.set_intensity_percent(0.0)
            rig.backlight.set_intensity_percent(100.0)
        self.marker.emit(found)

    def run(self, name: str) -> None:
        from fibrobot_core.calibration.run import CalibrationRun
        from fibrobot_core.errors import FibrobotError

        auto = self.session.worker.auto
        bench = auto.bench
        try:
            centre = bench.simulation.calibration_start(name) if bench.simulated else None
            run = CalibrationRun(bench, name, self.session.calibration_settings or _default_settings(),
                                 centre_um=centre, cancel=self.cancel,
                                 progress=lambda phase, k, n: self.progress.emit(phase, k, n))
            cal = run.run()
            self.done.emit(cal, None)
        except FibrobotError as exc:
            self.done.emit(None, str(exc))
        finally:
            try:
                auto.recover()  # the grippers back to where the sequences expect them
            except FibrobotError:
                pass


def _default_settings():
    from fibrobot_core.calibration.run import CalibrationSettings

    return CalibrationSettings()


class _ChoosePage(QWizardPage):
    def __init__(self, names):
        super().__init__()
        self.setTitle("Manipulator")
        self.setSubTitle("Which manipulator to calibrate at the current zoom. On the real rig, jog its jaw to "
                         "the middle of both views first.")
        lay = QVBoxLayout(self)
        self.combo = QComboBox()
        self.combo.addItems(names)
        lay.addWidget(self.combo)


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
        self.result.setText("checking…")
        self.completeChanged.emit()
        self.wiz.request_marker.emit(self.wiz.manipulator())

    def show_found(self, found: list) -> None:
        lines = [f"camera {k + 1}: " + ("not found" if p is None else p if isinstance(p, str) else
                                        f"designated dot at ({p[0]:.1f}, {p[1]:.1f}) px") for k, p in enumerate(found)]
        self.ok = bool(found) and all(p is not None and not isinstance(p, str) for p in found)
        self.result.setText("\n".join(lines) + ("" if self.ok else "\n\nMove the jaw into both views and check again."))
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802
        return self.ok


class _RunPage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Calibration run")
        self.setSubTitle("The jaw moves through the calibration grid, then the validation cuboid, the tip and the "
                         "rotary axis are measured.")
        lay = QVBoxLayout(self)
        self.phase = QLabel("")
        self.bar = QProgressBar()
        self.cancel = QPushButton("Cancel the run")
        self.cancel.clicked.connect(lambda: self.wiz.job.cancel.set())
        lay.addWidget(self.phase)
        lay.addWidget(self.bar)
        lay.addWidget(self.cancel)
        self.finished_run = False

    def initializePage(self) -> None:  # noqa: N802
        self.finished_run = False
        self.wiz.job.cancel.clear()
        self.wiz.request_run.emit(self.wiz.manipulator())

    def on_progress(self, phase: str, k: int, n: int) -> None:
        self.phase.setText(f"{phase}: {k} of {n}")
        self.bar.setMaximum(max(n, 1))
        self.bar.setValue(k)

    def on_done(self) -> None:
        self.finished_run = True
        self.completeChanged.emit()

    def isComplete(self) -> bool:  # noqa: N802
        return self.finished_run


class _ResultPage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Result")
        lay = QVBoxLayout(self)
        self.text = QLabel("")
        self.text.setWordWrap(True)
        self.history = QListWidget()
        lay.addWidget(self.text)
        lay.addWidget(QLabel("Calibrations in the store (Finish saves this one):"))
        lay.addWidget(self.history)

    def initializePage(self) -> None:  # noqa: N802
        cal, error = self.wiz.result
        if cal is None:
            self.text.setText(f"The run failed: {error}")
        else:
            lines = [f"{c.name}: {c.solve.error.rms_px:.3f} px RMS, max {c.solve.error.max_px:.2f} px, "
                     f"{len(c.solve.rejected)} points rejected" for c in cal.cameras]
            v = cal.validation
            if v is not None:
                lines.append(f"validation ({v.points} points): mean {v.mean_um:.2f} µm, max {v.max_um:.2f} µm")
            if cal.marker_to_tip_um is not None:
                lines.append("marker-to-tip offset: " + ", ".join(f"{x:.1f}" for x in cal.marker_to_tip_um) + " µm")
            if cal.rotary_axis is not None:
                lines.append("rotary axis through " + ", ".join(f"{x:.0f}" for x in cal.rotary_axis.centre_um) + " µm")
            lines += [f"note: {n}" for n in cal.notes]
            self.text.setText("\n".join(lines))
        self.history.clear()
        for c in self.wiz.store().history(self.wiz.manipulator()):
            self.history.addItem(f"{c.created:%Y-%m-%d %H:%M} zoom {c.zoom} ({c.path.name})")

    def isComplete(self) -> bool:  # noqa: N802
        return self.wiz.result[0] is not None


class CalibrationWizard(QWizard):
    request_marker = Signal(str)
    request_run = Signal(str)

    def __init__(self, session, store_folder, parent=None):
        super().__init__(parent)
        from PySide6.QtCore import Qt

        self.setWindowTitle("Calibrate a manipulator")
        self.session, self.store_folder = session, store_folder
        self.job = CalibrationJob(session)
        self.job.moveToThread(session.thread)
        self.request_marker.connect(self.job.check_marker, Qt.ConnectionType.QueuedConnection)
        self.request_run.connect(self.job.run, Qt.ConnectionType.QueuedConnection)
        names = list(session.worker.auto.bench.rig.manipulators)
        self.choose = _ChoosePage(names)
        self.marker_page = _MarkerPage(self)
        self.run_page = _RunPage(self)
        self.result_page = _ResultPage(self)
        for p in (self.choose, self.marker_page, self.run_page, self.result_page):
            self.addPage(p)
        self.job.marker.connect(self.marker_page.show_found)
        self.job.progress.connect(self.run_page.on_progress)
        self.job.done.connect(self._done)
        self.result = (None, None)
        self.saved_to = None

    def manipulator(self) -> str:
        return self.choose.combo.currentText()

    def store(self):
        from fibrobot_core.calibration.store import CalibrationStore

        return CalibrationStore(self.store_folder)

    def _done(self, cal, error) -> None:
        self.result = (cal, error)
        self.run_page.on_done()
        if cal is not None:
            self.next()

    def accept(self) -> None:
        from fibrobot_core.calibration.store import calibration_document

        cal = self.result[0]
        if cal is not None:
            self.saved_to = self.store().save(calibration_document(cal, profile=self.session.worker.auto.profile))
        super().accept()
