"""The operator's log: one plain sentence a line, with the time of day and its level (info, warning,
error); filtered by level and text.  Bounded: the newest ``MAX_LINES`` are kept (hours of live
view and cycles must not grow the application's memory)."""

from __future__ import annotations

import datetime as dt
from collections import deque

from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QLineEdit, QPlainTextEdit, QVBoxLayout, QWidget

LEVELS = {"all": 0, "info": 1, "warning": 2, "error": 3}
MAX_LINES = 5000


class LogPanel(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.text = QPlainTextEdit()
        self.text.setReadOnly(True)
        self.text.setMaximumBlockCount(MAX_LINES)
        self.lines: deque[tuple[str, str, str]] = deque(maxlen=MAX_LINES)  # (time of day, level, sentence)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        filters = QHBoxLayout()
        self.level = QComboBox()
        self.level.addItems(list(LEVELS))
        self.filter = QLineEdit()
        self.filter.setPlaceholderText("filter text")
        filters.addWidget(QLabel("level"))
        filters.addWidget(self.level)
        filters.addWidget(self.filter)
        layout.addLayout(filters)
        layout.addWidget(self.text)
        self.level.currentTextChanged.connect(self._refilter)
        self.filter.textChanged.connect(self._refilter)

    def add(self, text: str, level: str = "info") -> None:
        """``text`` at ``level`` ("info", "warning" or "error"), stamped with the time of day."""
        if level not in LEVELS or level == "all":
            raise ValueError(f"log level {level!r}: one of info, warning, error")
        line = (dt.datetime.now().strftime("%H:%M:%S"), level, text)
        self.lines.append(line)
        if self._shown(line):
            self.text.appendPlainText(self._format(line))

    @staticmethod
    def _format(line: tuple[str, str, str]) -> str:
        when, level, text = line
        return f"{when}  {level:<7}  {text}"

    def _shown(self, line: tuple[str, str, str]) -> bool:
        _when, level, text = line
        return (LEVELS[level] >= LEVELS[self.level.currentText()]
                and self.filter.text().lower() in text.lower())

    def _refilter(self, *_) -> None:
        self.text.setPlainText("\n".join(self._format(line) for line in self.lines if self._shown(line)))
