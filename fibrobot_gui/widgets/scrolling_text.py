"""A text of any length in a fixed height: word-wrapped, scrolling when longer than its lines, and
whole in its tooltip.  A panel holding one keeps its size whatever the text (no relayout: the
buttons beside it are never squeezed)."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFrame, QLabel, QScrollArea, QSizePolicy


class ScrollingText(QScrollArea):
    """``setText`` / ``text`` as a QLabel's (rich text allowed)."""

    def __init__(self, lines: int = 3, parent=None):
        super().__init__(parent)
        self.label = QLabel("")
        self.label.setWordWrap(True)
        self.label.setAlignment(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop)
        self.label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.setWidget(self.label)
        self.setWidgetResizable(True)
        self.setFrameShape(QFrame.Shape.NoFrame)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setFixedHeight(lines * self.fontMetrics().lineSpacing() + 6)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        self.setMinimumWidth(60)

    def setText(self, text: str) -> None:  # noqa: N802 (QLabel's name)
        self.label.setText(text)
        self.setToolTip(text)
        self.verticalScrollBar().setValue(0)

    def text(self) -> str:
        return self.label.text()

    def setWordWrap(self, _on: bool) -> None:  # noqa: N802 (QLabel's name: always wrapped)
        pass
