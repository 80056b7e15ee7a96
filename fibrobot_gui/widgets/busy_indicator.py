"""The busy indicator: what the rig's worker is doing, shown (a moving bar and its name) once it has
taken longer than ``DELAY_MS``; gone when it is done.  Quick actions never flicker it."""

from __future__ import annotations

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QSizePolicy, QWidget

DELAY_MS = 300


class BusyIndicator(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        row = QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        self.bar = QProgressBar()
        self.bar.setRange(0, 0)  # busy: no end known
        self.bar.setFixedSize(90, 14)
        self.bar.setTextVisible(False)
        self.label = QLabel("")
        self.label.setFixedWidth(240)  # a fixed size: the status bar does not relayout
        self.label.setSizePolicy(QSizePolicy.Policy.Fixed, QSizePolicy.Policy.Preferred)
        row.addWidget(self.bar)
        row.addWidget(self.label)
        self.what = ""
        self.shown_for: list[str] = []  # what it was shown for (the newest 20)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(DELAY_MS)
        self._timer.timeout.connect(self._show)
        self.setVisible(False)

    def working(self, what: str) -> None:
        """A slot of the session's ``working``: ``what`` has begun ("": the worker is done)."""
        self.what = what
        if what:
            self._timer.start()
        else:
            self._timer.stop()
            self.setVisible(False)

    def _show(self) -> None:
        if not self.what:
            return
        text = self.what + "…"
        self.label.setText(self.label.fontMetrics().elidedText(text, Qt.TextElideMode.ElideRight, self.label.width()))
        self.label.setToolTip(text)
        self.setVisible(True)
        self.shown_for.append(self.what)
        del self.shown_for[:-20]
