"""The questions before the procedures that move the tips without a target the operator chose:
referencing (the axes move while their positions are unknown) and touch-down (each tip lowered onto
the glass)."""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

WARNING = ("The axes will move to find their reference marks, the manipulators' Z axes first (upward), "
           "then the others in the rig profile's order.\n\n"
           "Until their positions are known the keep-out zones cannot be checked: make sure the grippers "
           "have room to move and nothing lies in their way.\n\n"
           "STOP ALL (Esc) or Abort stops every axis at once.")


TOUCH_DOWN = ("Each calibrated jaw goes over the glass beside the view's middle and is lowered slowly "
              "(10 µm/s) until it touches the glass, then raised back to its ready position; the glass "
              "heights found are used for every cycle from then on.\n\n"
              "Take the sample off where the tips come down, or make sure only bare glass lies there.\n\n"
              "STOP ALL (Esc) or Abort stops every axis at once.")


def confirm_referencing(parent, controller: str | None, axes: list[str] | None) -> bool:
    """Asks the operator; True to go on."""
    which = "every axis" if controller is None else f"controller {controller}'s axes ({', '.join(axes or ())})"
    return _ask(parent, "Reference the rig", f"Reference {which}?", WARNING, "Reference")


def confirm_touch_down(parent) -> bool:
    return _ask(parent, "Touch down", "Lower each jaw onto the glass to measure its height?", TOUCH_DOWN,
                "Touch down")


def _ask(parent, title: str, question: str, details: str, action: str) -> bool:
    box = QMessageBox(QMessageBox.Icon.Warning, title, question, parent=parent)
    box.setInformativeText(details)
    go = box.addButton(action, QMessageBox.ButtonRole.AcceptRole)
    box.addButton(QMessageBox.StandardButton.Cancel)
    box.setDefaultButton(QMessageBox.StandardButton.Cancel)
    box.exec()
    return box.clickedButton() is go
