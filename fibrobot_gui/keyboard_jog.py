"""Keyboard jogging wherever the main window has the focus (a camera view, a button, the window
itself), not only in the devices panel: arrows move the chosen manipulator in x / y, Page Up / Down
in z (:meth:`DevicesPanel.jog_key`).  Where a key has its own meaning -- a text or number field, a
list, a table, the log -- it keeps it; in a wizard or a dialog nothing jogs."""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QAbstractSpinBox,
    QApplication,
    QComboBox,
    QLineEdit,
    QPlainTextEdit,
    QTextEdit,
    QWidget,
)

from fibrobot_gui.widgets.devices_panel import JOG_KEYS

OWN_ARROWS = (QLineEdit, QAbstractSpinBox, QComboBox, QAbstractItemView, QTextEdit, QPlainTextEdit)


class KeyboardJog(QObject):
    """Installed on the application (key events go to the focused widget, not its window)."""

    def __init__(self, window, devices):
        super().__init__(window)
        self.window, self.devices = window, devices
        QApplication.instance().installEventFilter(self)

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 (Qt's name)
        if event.type() != QEvent.Type.KeyPress or event.key() not in JOG_KEYS:
            return False
        if event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier:
            return False  # Shift+arrow, Ctrl+arrow: not a jog
        target = QApplication.focusWidget() or obj
        if not isinstance(target, QWidget) or target.window() is not self.window:
            return False
        if isinstance(target, OWN_ARROWS) and target is not self.devices.table:
            return False
        return self.devices.jog_key(event.key())

    def remove(self) -> None:
        QApplication.instance().removeEventFilter(self)
