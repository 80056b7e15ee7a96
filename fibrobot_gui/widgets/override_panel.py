"""Supervised mode: the proposal waiting for the operator, and the override.

Drag a grasp point in either camera view: it snaps to the target's skeleton
as that view sees it, the other view and the 3D view follow, and the rules
are checked at once (warnings listed here).  Accept sends the points (with
"Force" a point that breaks a rule, which is then marked), Reject asks for
the next target, Reset puts the points back.  Every override goes to the
event log and the measurement record with its displacement in µm.
"""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QCheckBox, QGridLayout, QPushButton, QWidget

from fibrobot_core.automation.override import OverrideRefused, OverrideSession
from fibrobot_core.automation.sequence import Decision
from fibrobot_core.automation.targets import project_to_view
from fibrobot_gui.widgets.scrolling_text import ScrollingText


class OverridePanel(QWidget):
    decided = Signal(object)  # Decision
    points_changed = Signal(dict, set)  # gripper -> [uv per view], forced grippers

    def __init__(self, parent=None):
        super().__init__(parent)
        g = QGridLayout(self)
        self.title = ScrollingText(lines=2)  # any length, in a fixed height, whole in its tooltip
        self.title.setText("no proposal waiting")
        self.warnings = ScrollingText(lines=3)
        self.warnings.setStyleSheet("color: #c77700;")
        self.accept_button = QPushButton("Accept")
        self.reject_button = QPushButton("Reject (next target)")
        self.reset_button = QPushButton("Reset")
        self.force_box = QCheckBox("Force points that break a rule")
        g.addWidget(self.title, 0, 0, 1, 3)
        g.addWidget(self.warnings, 1, 0, 1, 3)
        g.addWidget(self.force_box, 2, 0, 1, 3)
        g.addWidget(self.accept_button, 3, 0)
        g.addWidget(self.reject_button, 3, 1)
        g.addWidget(self.reset_button, 3, 2)
        self.accept_button.clicked.connect(self.accept)
        self.reject_button.clicked.connect(lambda: self._decide(Decision("reject")))
        self.reset_button.clicked.connect(self.reset)
        self.force_box.toggled.connect(self._force_toggled)
        self.session: OverrideSession | None = None
        self.frames = None
        self._enable(False)

    def _enable(self, on: bool) -> None:
        for w in (self.accept_button, self.reject_button, self.reset_button, self.force_box):
            w.setEnabled(on)

    def clear(self) -> None:
        """The cycle the last proposal belonged to is over: nothing waits, nothing is forced."""
        self.session = None
        self._enable(False)
        self.force_box.blockSignals(True)
        self.force_box.setChecked(False)
        self.force_box.blockSignals(False)
        self.title.setText("no proposal waiting")
        self.warnings.setText("")

    def _force_toggled(self, _on: bool) -> None:
        if self.session is not None:  # the points that break a rule drawn hollow (or filled again) at once
            self._emit_points()

    def show_proposal(self, proposal, frames) -> None:
        self.frames = frames
        self.session = OverrideSession(proposal, frames)
        self.force_box.blockSignals(True)
        self.force_box.setChecked(False)  # each proposal starts unforced
        self.force_box.blockSignals(False)
        c = proposal.candidate
        self.title.setText(f"proposed {c.kind} {c.entry['id']} ({c.length_um:.0f} µm): drag N / S"
                           + (" / W" if c.kind == "bond" else "") + " in a view, then Accept")
        self.warnings.setText("")
        self._enable(True)
        self._emit_points()

    def drop(self, view: int, gripper: str, u: float, v: float) -> None:
        if self.session is None:
            return
        warnings = self.session.move(gripper, view=view, uv_px=[u, v])
        self.warnings.setText("; ".join(warnings) if warnings else "all rules pass")
        self._emit_points()

    def _emit_points(self) -> None:
        n_views = len(self.frames["N"].matrices)
        uv = {g: [project_to_view(self.frames, "N", p, k)[0] for k in range(n_views)]
              for g, p in self.session.points.items()}
        forced = set(self.session.sources) if self.force_box.isChecked() and self.session.warnings() else set()
        self.points_changed.emit(uv, forced)

    def reset(self) -> None:
        if self.session is not None:
            self.session.reset()
            self.warnings.setText("")
            self._emit_points()

    def accept(self) -> None:
        if self.session is None:
            return
        if not self.session.sources:
            self._decide(Decision("accept"))
            return
        try:
            decision = self.session.decision(force=self.force_box.isChecked())
        except OverrideRefused as exc:
            self.warnings.setText(f"{exc}")
            return
        self._decide(decision)

    def _decide(self, decision: Decision) -> None:
        self.session = None
        self._enable(False)
        self.title.setText(f"sent: {decision.action}")
        self.decided.emit(decision)
