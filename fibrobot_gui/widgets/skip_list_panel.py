"""The skipped targets: the fibers (or bonds) a cycle failed on, not chosen again on this sample,
each with where it lies and why it failed; Clear lets every one be chosen again (a new sample on
the simulated rig, or other calibrations, clear it too)."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QListWidget, QPushButton, QSizePolicy, QVBoxLayout, QWidget


class SkipListPanel(QWidget):
    clear = Signal()
    count_changed = Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        column = QVBoxLayout(self)
        column.setContentsMargins(4, 4, 4, 4)
        row = QHBoxLayout()
        self.summary = QLabel("no target skipped")
        self.summary.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)  # (never widening)
        self.clear_button = QPushButton("Clear")
        self.clear_button.setToolTip("every skipped target may be chosen again (e.g. after the cause was fixed)")
        self.clear_button.setEnabled(False)
        row.addWidget(self.summary, 1)
        row.addWidget(self.clear_button)
        column.addLayout(row)
        self.list = QListWidget()
        self.list.setObjectName("skipped targets")
        self.list.setMinimumSize(60, 30)  # the bottom strip gives way as the results table does
        column.addWidget(self.list, 1)
        self.clear_button.clicked.connect(self.clear)

    def show_entries(self, entries: list) -> None:
        """The skip list now (each a SkippedTarget: its place on the sample and its cause)."""
        self.list.clear()
        for e in entries:
            self.list.addItem(f"{e.describe()} (attempt {e.attempt})")
            self.list.item(self.list.count() - 1).setToolTip(e.cause)
        n = len(entries)
        self.summary.setText(f"{n} target{'s' if n != 1 else ''} skipped on this sample: not chosen again"
                             if n else "no target skipped")
        self.clear_button.setEnabled(bool(n))
        self.count_changed.emit(n)
