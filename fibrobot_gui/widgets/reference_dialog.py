"""The question before referencing: the axes will move while their positions are unknown."""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

WARNING = ("The axes will move to find their reference marks, the manipulators' Z axes first (upward), "
           "then the others in the rig profile's order.\n\n"
           "Until their positions are known the keep-out zones cannot be checked: make sure the grippers "
           "have room to move and nothing lies in their way.\n\n"
           "STOP ALL (Esc) or Abort stops every axis at once.")


def confirm_referencing(parent, controller: str | None, axes: list[str] | None) -> bool:
    """Asks the operator; True to go on."""
    which = "every axis" if controller is None else f"controller {controller}'s axes ({', '.join(axes or ())})"
    box = QMessageBox(QMessageBox.Icon.Warning, "Reference the rig", f"Reference {which}?", parent=parent)
    box.setInformativeText(WARNING)
    go = box.addButton("Reference", QMessageBox.ButtonRole.AcceptRole)
    box.addButton(QMessageBox.StandardButton.Cancel)
    box.setDefaultButton(QMessageBox.StandardButton.Cancel)
    box.exec()
    return box.clickedButton() is go
