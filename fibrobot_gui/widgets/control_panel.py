"""Mode, Detect once, Live analysis, Auto-grasp with its session's goal (until N
succeed, at most M attempts; 0: no such limit), Supervised, Pause, Abort and
Stop all (Esc, anywhere in the application: the window's shortcut stops every
axis at once, whatever else is running); the current step, its progress and
the elapsed time.  The texts end with what they describe: the progress of a
cycle that did not succeed stays at the step it reached, a refusal goes when
its cause does, Pause says PAUSED.  The session's line says its progress
(successes of attempts) and why it paused or ended; Auto-grasp resumes a
paused session, its counts carried on.  STOPPED, PAUSED and RIG BUSY are also in
the window's banner, which holds the Resume button."""

from __future__ import annotations

import html
import time

from PySide6.QtCore import QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QGridLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QSizePolicy,
    QSpinBox,
    QWidget,
)

from fibrobot_core.zoom import same_zoom
from fibrobot_gui.widgets.scrolling_text import ScrollingText

REFUSED_STYLE = "<span style='color:#b00020; font-weight:bold'>REFUSED: "
DEFAULT_GOAL = (1, 1)  # until 1 succeeds, at most 1 attempt: one click, one cycle, unless the operator asks more


class ControlPanel(QWidget):
    detect = Signal()
    autograsp = Signal()
    stop_all = Signal()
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
        self.stop_button.setToolTip("stops every axis and whatever runs (Esc anywhere in the application, "
                                    "wizards included)")
        self.stop_button.setMinimumHeight(44)  # never squeezed unreadable by the texts below it
        g.addWidget(self.detect_button, 1, 0)
        g.addWidget(self.live_box, 1, 1)
        g.addWidget(self.auto_button, 2, 0)
        g.addWidget(self.supervised_box, 2, 1)
        g.addWidget(self.pause_button, 3, 0)
        g.addWidget(self.abort_button, 3, 1)
        g.addWidget(self.stop_button, 4, 0, 1, 2)
        self.until_box = self._goal_box("until ", " succeed", "no success goal", DEFAULT_GOAL[0],
                                        "the session ends once this many cycles have succeeded (0: no such goal)")
        self.attempts_box = self._goal_box("at most ", " attempts", "no attempt limit", DEFAULT_GOAL[1],
                                           "the session ends once this many cycles have been attempted (0: no "
                                           "limit); it also ends when nothing graspable is left")
        g.addWidget(self.until_box, 5, 0)
        g.addWidget(self.attempts_box, 5, 1)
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
        self.abort_button.clicked.connect(self.abort)
        self.pause_button.toggled.connect(self.pause)
        self.pause_button.toggled.connect(self._paused)
        self.live_box.toggled.connect(self.live)
        self.supervised_box.toggled.connect(self.supervised)
        self._t0 = None
        self._step_text = "idle"  # what the step label says when not paused
        self._refused = ""  # the refusal shown, until its cause goes
        self._counts = ""  # the session's progress (the outcome's first line)
        self._session_end = ""  # why it paused or ended
        self._session_goal = ""  # what the running session's goal says
        self._cycle_html = ""  # the last cycle's outcome, under the session's line
        self.in_session = False  # a session runs: the button waits for its end, not for each cycle's
        self.session_paused = False  # Auto-grasp resumes it
        self._tick = QTimer(self)
        self._tick.timeout.connect(self._show_elapsed)
        self.set_ready(False)

    @staticmethod
    def _goal_box(prefix: str, suffix: str, none: str, value: int, tip: str) -> QSpinBox:
        box = QSpinBox()
        box.setRange(0, 999)
        box.setPrefix(prefix)
        box.setSuffix(suffix)
        box.setSpecialValueText(none)  # shown at 0
        box.setValue(value)
        box.setToolTip(tip)
        # as wide as its column, never widening it (the right column fits 1024 x 700)
        box.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        box.setMinimumWidth(90)
        return box

    def goal(self) -> tuple[int, int]:
        """(until N succeed, at most M attempts), 0 meaning no such limit."""
        return self.until_box.value(), self.attempts_box.value()

    def session_state(self, state: str, why: str) -> None:
        """A session's "running" (its goal), "paused" or "ended" (why)."""
        self.in_session = state == "running"
        self.session_paused = state == "paused"
        if state == "running":
            self.auto_button.setEnabled(False)
            self._session_goal = why
            return
        self.auto_button.setEnabled(True)
        self.mode.setEnabled(self._switchable)
        self._session_end = f"session {state}: {why}" + ("; Auto-grasp resumes it" if state == "paused" else "")
        self._show_outcome()

    def session_progress(self, counts: dict) -> None:
        """After each attempt: successes, attempts and the goal's numbers (None: no such limit)."""
        goal = counts.get("until_success")
        most = counts.get("max_attempts")
        self._counts = (f"session: {counts['successes']}" + (f" of {goal}" if goal else "") + " succeeded, "
                        f"{counts['attempts']}" + (f" of at most {most}" if most else "") + " attempts")
        self._show_outcome()

    @property
    def session_text(self) -> str:
        """The session's line (plain): its progress, and why it paused or ended."""
        return " — ".join(t for t in (self._counts, self._session_end) if t)

    def _show_outcome(self) -> None:
        """The outcome area: the session's line (when a session has said something), the last cycle's
        outcome under it."""
        if self._refused:  # (a session that could not start: the refusal says why, until its cause goes)
            return
        line = self.session_text
        colour = "#b00020" if self.session_paused else "#555"
        session = f"<span style='color:{colour}'>{html.escape(line)}</span>" if line else ""
        self.outcome.setText("<br>".join(t for t in (session, self._cycle_html) if t))  # (whole in its tooltip)

    def set_ready(self, ready: bool, why: str = "") -> None:
        """``why``: what keeps Detect and Auto-grasp off (e.g. no calibration yet): shown in their place."""
        for w in (self.detect_button, self.auto_button, self.live_box):
            w.setEnabled(ready)
        self.mode.setEnabled(self._switchable and (ready or bool(why)))  # (a rig is open)
        for w in (self.detect_button, self.auto_button):
            w.setToolTip(why)
        if why:
            self.outcome.setText(f"<span style='color:#b00020'>{why}</span>")
        elif self.outcome.text().startswith("<span style='color:#b00020'>") and not self._refused:
            self.outcome.setText("")

    def cycle_started(self) -> None:
        self._t0 = time.monotonic()
        if not self.session_paused:  # (a resumed session keeps its counts)
            self._counts = self._session_goal = ""
        self._session_end = self._cycle_html = ""
        self._tick.start(200)
        self.auto_button.setEnabled(False)
        self.mode.setEnabled(False)  # not while a cycle runs
        self._refused = ""
        self.outcome.setText("")
        self.progress.setValue(0)
        self.progress.setFormat("%p %")
        self._set_step("starting the cycle…")

    def on_step(self, name: str, index: int, total: int) -> None:
        self._set_step(f"step {index + 1}/{total}: {name}")
        self.progress.setMaximum(total)
        self.progress.setValue(index + 1)

    @property
    def current_step(self) -> str:
        """What the step label says, without the PAUSED mark ("idle" between cycles)."""
        return self._step_text

    def _set_step(self, text: str) -> None:
        self._step_text = text
        paused = self.pause_button.isChecked()
        self.step_label.setText(f"PAUSED at {text}" if paused and text != "idle" else "PAUSED" if paused else text)

    def _paused(self, on: bool) -> None:
        self._set_step(self._step_text)

    def cycle_finished(self, result) -> None:
        if not self.in_session:  # (a session's next cycle follows: the button waits for its end)
            self._tick.stop()
            self.auto_button.setEnabled(True)
            self.mode.setEnabled(self._switchable)
        self._show_elapsed()
        if result.outcome == "success":
            self.progress.setValue(self.progress.maximum())
            self.progress.setFormat("%v of %m steps")
        else:  # where it ended, not 100 %
            self.progress.setFormat(f"%v of %m steps: {result.outcome}")
        colour = {"success": "#2e7d32", "nothing": "#555"}.get(result.outcome, "#b00020")
        text = f"{result.outcome.upper()}" + (f": {result.cause}" if result.cause else "")
        text += f" — {result.cycle_s:.1f} s (compute {result.compute_s:.2f} s)"
        self._cycle_html = f"<span style='color:{colour}; font-weight:bold'>{text}</span>"
        self._show_outcome()
        self._set_step("idle")

    def cycle_refused(self, why: str) -> None:
        """The cycle could not start (e.g. the zoom differs from the calibrations'): ready again, and why."""
        self._tick.stop()
        self.auto_button.setEnabled(True)
        self.mode.setEnabled(self._switchable)
        self._set_step("idle")
        self.progress.setValue(0)
        self.progress.setFormat("refused: nothing moved")
        self._refused = why
        self.outcome.setText(f"{REFUSED_STYLE}{why}</span>")

    def imaging_changed(self, state: dict) -> None:
        """The optics read back: a refusal for the zoom goes once the zoom is the calibrations' again."""
        zoom, calibrated = state.get("zoom"), state.get("calibrated_zoom")
        if (self._refused and "zoom" in self._refused and zoom is not None and calibrated is not None
                and same_zoom(zoom, calibrated)):
            self._refused = ""
            self.outcome.setText(f"zoom {zoom:.2f}: the calibrations' again, Auto-grasp can start")

    def stopped(self, why: str) -> None:
        """STOP ALL went out: said (the banner has what was stopped, and Resume)."""
        self._tick.stop()
        self._set_step("STOPPED")
        self.outcome.setText("<span style='color:#b00020; font-weight:bold'>STOPPED: nothing moves until you "
                             "press Resume (above the views)</span>")
        self.outcome.setToolTip(why)

    def resumed(self) -> None:
        self._set_step("idle")
        if self._refused.startswith("stopped"):
            self._refused = ""
        self.outcome.setText("")

    def _show_elapsed(self) -> None:
        if self._t0 is not None:
            self.elapsed.setText(f"elapsed {time.monotonic() - self._t0:.1f} s (wall)")
