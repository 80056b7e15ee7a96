"""The banner over the camera views: what the rig is in now, in words and colour.

STOPPED (red: what the stop stopped, the problems it met, and the Resume the operator must press:
nothing moves until then), PAUSED (amber: the cycle holds at its next checkpoint until Pause is
released), RIG BUSY (blue: a procedure holds the rig — opening, calibrating, a cycle — and what it
is), or ready (grey).  The stop outranks a pause, a pause a busy rig.  Its height never changes.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFontMetrics
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QSizePolicy, QWidget

STYLES = {"stopped": "#b00020", "paused": "#b26a00", "busy": "#1f4f8f", "ready": "#3a3f47"}


class StatusBanner(QWidget):
    resume = Signal()  # the operator's word that the rig may move again after a stop

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setObjectName("statusBanner")
        self.setAttribute(Qt.WidgetAttribute.WA_StyledBackground, True)  # the colour fills it
        row = QHBoxLayout(self)
        row.setContentsMargins(8, 3, 8, 3)
        self.label = QLabel("")
        self.label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)  # long texts elide
        self.resume_button = QPushButton("Resume after the stop")
        self.resume_button.setToolTip("after STOP ALL nothing moves until you press this")
        self.resume_button.clicked.connect(self.resume)
        row.addWidget(self.label, 1)
        row.addWidget(self.resume_button)
        self.setFixedHeight(max(34, self.resume_button.sizeHint().height() + 6))
        self._stop: tuple[str, list, list] | None = None  # why, what was stopped, problems
        self._paused = False
        self._busy = ""
        self._text = ""
        self._show()

    # -- what the window tells it ---------------------------------------------------------
    def stopped(self, why: str, what: list[str], problems: list[str]) -> None:
        self._stop = (why, list(what), list(problems))
        self._show()

    def resumed(self) -> None:
        self._stop = None
        self._show()

    def set_paused(self, on: bool) -> None:
        self._paused = on
        self._show()

    def set_busy(self, what: str) -> None:
        """``what`` holds the rig now ("" : nothing)."""
        self._busy = what
        self._show()

    @property
    def state(self) -> str:
        return "stopped" if self._stop else "paused" if self._paused else "busy" if self._busy else "ready"

    def text(self) -> str:
        """The whole text (the label elides it to its width; its tooltip has it whole)."""
        return self._text

    def resizeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        super().resizeEvent(event)
        self._elide()

    def _elide(self) -> None:
        width = max(40, self.label.width())
        self.label.setText(QFontMetrics(self.label.font()).elidedText(self._text, Qt.TextElideMode.ElideRight, width))

    # -- drawing ----------------------------------------------------------------------------
    def _show(self) -> None:
        state = self.state
        if state == "stopped":
            why, what, problems = self._stop
            stopped = "; ".join(what) if what else "every axis"
            text = f"STOPPED: nothing moves until you press Resume. Stopped {stopped} ({why})."
            if problems:
                text += " Problems: " + "; ".join(problems)
        elif state == "paused":
            text = "PAUSED: the cycle holds at its next step until you release Pause (Abort ends it)."
        elif state == "busy":
            text = f"RIG BUSY: {self._busy}"
        else:
            text = "ready"
        self._text = text
        self._elide()
        self.label.setToolTip(text)
        self.resume_button.setVisible(state == "stopped")
        colour = STYLES[state]
        self.setStyleSheet(f"#statusBanner {{ background: {colour}; }} QLabel {{ color: white; font-weight: "
                           f"{'bold' if state != 'ready' else 'normal'}; }}")
