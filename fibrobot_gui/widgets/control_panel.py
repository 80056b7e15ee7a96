"""Mode, Detect once, Live analysis, Auto-grasp, Supervised, Pause, Abort and
Stop all (Esc: stops every axis at once, whatever else is running); the
current step, its progress and the elapsed time."""

from __future__ import annotations

import time

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QGridLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QWidget,
)

from fibrobot_gui.widgets.scrolling_text import ScrollingText


class ControlPanel(QWidget):
    detect = Signal()
    autograsp = Signal()
    stop_all = Signal()
    resume = Signal()  # the operator's word that the rig may move again after a stop
    abort = Signal()
    pause = Signal(bool)
    live = Signal(bool)
    supervised = Signal(bool)

    def __init__(self, mode: str, parent=None):
        super().__init__(parent)
        g = QGridLayout(self)
        self.mode = QComboBox()
        self.mode.addItems(["wet", "dry-fiber", "bond"])
        self.mode.setCurrentText(mode)
        # Fibrobot II's modes (dry fiber, bond) switch on the open rig; the wet mode is Fibrobot I's
        # (another rig, one camera): chosen at start (--mode wet)
        self.mode.setEnabled(False)
        self._switchable = mode != "wet"
        if self._switchable:
            self.mode.model().item(0).setEnabled(False)
        else:
            for k in (1, 2):
                self.mode.model().item(k).setEnabled(False)
        g.addWidget(QLabel("Mode"), 0, 0)
        g.addWidget(self.mode, 0, 1)
        self.detect_button = QPushButton("Detect once")
        self.live_box = QCheckBox("Live analysis")
        self.auto_button = QPushButton("Auto-grasp")
        self.auto_button.setStyleSheet("font-weight: bold; padding: 6px;")
        self.supervised_box = QCheckBox("Supervised")
        self.pause_button = QPushButton("Pause")
        self.pause_button.setCheckable(True)
        self.abort_button = QPushButton("Abort")
        self.stop_button = QPushButton("STOP ALL (Esc)")
        self.stop_button.setStyleSheet("background: #b00020; color: white; font-weight: bold; padding: 10px;")
        self.stop_button.setShortcut(Qt.Key.Key_Escape)
        self.stop_button.setMinimumHeight(44)  # never squeezed unreadable by the texts below it
        g.addWidget(self.detect_button, 1, 0)
        g.addWidget(self.live_box, 1, 1)
        g.addWidget(self.auto_button, 2, 0)
        g.addWidget(self.supervised_box, 2, 1)
        g.addWidget(self.pause_button, 3, 0)
        g.addWidget(self.abort_button, 3, 1)
        g.addWidget(self.stop_button, 4, 0, 1, 2)
        self.resume_button = QPushButton("Resume after the stop")
        self.resume_button.setEnabled(False)
        self.resume_button.setToolTip("after STOP ALL nothing moves until you press this")
        g.addWidget(self.resume_button, 5, 0, 1, 2)
        self.step_label = QLabel("idle")
        self.progress = QProgressBar()
        self.elapsed = QLabel("")
        self.outcome = ScrollingText(lines=3)  # any length, in a fixed height (STOP ALL keeps its room)
        g.addWidget(self.step_label, 6, 0)
        g.addWidget(self.elapsed, 6, 1)
        g.addWidget(self.progress, 7, 0, 1, 2)
        g.addWidget(self.outcome, 9, 0, 1, 2)
        g.setRowStretch(10, 1)
        self.detect_button.clicked.connect(self.detect)
        self.auto_button.clicked.connect(self.autograsp)
        self.stop_button.clicked.connect(self.stop_all)
        self.resume_button.clicked.connect(self.resume)
        self.abort_button.clicked.connect(self.abort)
        self.pause_button.toggled.connect(self.pause)
        self.live_box.toggled.connect(self.live)
        self.supervised_box.toggled.connect(self.supervised)
        self._t0 = None
        self._tick = QTimer(self)
        self._tick.timeout.connect(self._show_elapsed)
        self.set_ready(False)

    def set_ready(self, ready: bool, why: str = "") -> None:
        """``why``: what keeps Detect and Auto-grasp off (e.g. no calibration yet): shown in their place."""
        for w in (self.detect_button, self.auto_button, self.live_box):
            w.setEnabled(ready)
        self.mode.setEnabled(self._switchable and (ready or bool(why)))  # (a rig is open)
        for w in (self.detect_button, self.auto_button):
            w.setToolTip(why)
        if why:
            self.outcome.setText(f"<span style='color:#b00020'>{why}</span>")
        elif self.outcome.text().startswith("<span style='color:#b00020'>") and "REFUSED" not in self.outcome.text():
            self.outcome.setText("")

    def cycle_started(self) -> None:
        self._t0 = time.monotonic()
        self._tick.start(200)
        self.auto_button.setEnabled(False)
        self.mode.setEnabled(False)  # not while a cycle runs
        self.outcome.setText("")

    def on_step(self, name: str, index: int, total: int) -> None:
        self.step_label.setText(f"step {index + 1}/{total}: {name}")
        self.progress.setMaximum(total)
        self.progress.setValue(index + 1)

    def cycle_finished(self, result) -> None:
        self._tick.stop()
        self._show_elapsed()
        self.auto_button.setEnabled(True)
        self.mode.setEnabled(self._switchable)
        self.progress.setValue(self.progress.maximum())
        colour = {"success": "#2e7d32", "nothing": "#555"}.get(result.outcome, "#b00020")
        text = f"{result.outcome.upper()}" + (f": {result.cause}" if result.cause else "")
        text += f" — {result.cycle_s:.1f} s (compute {result.compute_s:.2f} s)"
        self.outcome.setText(f"<span style='color:{colour}; font-weight:bold'>{text}</span>")
        self.step_label.setText("idle")

    def cycle_refused(self, why: str) -> None:
        """The cycle could not start (e.g. the zoom differs from the calibrations'): ready again, and why."""
        self._tick.stop()
        self.auto_button.setEnabled(True)
        self.mode.setEnabled(self._switchable)
        self.step_label.setText("idle")
        self.outcome.setText(f"<span style='color:#b00020; font-weight:bold'>REFUSED: {why}</span>")

    def stopped(self, why: str) -> None:
        """STOP ALL went out: said, and Resume offered (nothing moves until it is pressed)."""
        self._tick.stop()
        self.resume_button.setEnabled(True)
        self.step_label.setText("STOPPED")
        self.outcome.setText("<span style='color:#b00020; font-weight:bold'>STOPPED: nothing moves until you "
                             "press Resume</span>")
        self.outcome.setToolTip(why)

    def resumed(self) -> None:
        self.resume_button.setEnabled(False)
        self.step_label.setText("idle")
        self.outcome.setText("")

    def _show_elapsed(self) -> None:
        if self._t0 is not None:
            self.elapsed.setText(f"elapsed {time.monotonic() - self._t0:.1f} s (wall)")
