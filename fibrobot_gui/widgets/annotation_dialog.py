"""Annotating offline images: the operator's own grasp choices, clicked on the camera views and
written as the CSV that ``fibrobot evaluate`` scores the algorithm against (SPEC 4's validation;
the format: :mod:`fibrobot_core.grasp.operator_csv`).  A fiber takes two clicks (its two grasp
points), a bond three (N's and S's on the primary fiber, then W's on the secondary).

:class:`Annotations` holds the marks (no Qt); :class:`AnnotationDialog` is the tool window beside
the views: what to mark, what is marked, undo, save.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QPushButton,
    QVBoxLayout,
)

from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.files import write_text_atomically
from fibrobot_core.grasp.operator_csv import BOND, FIBER, POINTS_PER_KIND, operator_csv_text

#: what each click of an object is, in order
POINT_NAMES = {FIBER: ("first grasp point", "second grasp point"),
               BOND: ("N's point on the primary fiber", "S's point on the primary fiber, across the bond",
                      "W's point on the secondary fiber")}


class Annotations:
    """The objects marked so far, as (image name, kind, points (n, 2)) rows, and the one being marked."""

    def __init__(self):
        self.rows: list[tuple[str, str, np.ndarray]] = []
        self.kind = FIBER
        self.pending: list[tuple[float, float]] = []
        self.pending_image: str | None = None

    def set_kind(self, kind: str) -> None:
        if kind not in POINTS_PER_KIND:
            raise BadInputError(f"an annotation is a fiber or a bond, not {kind!r}")
        self.kind, self.pending, self.pending_image = kind, [], None

    def click(self, image: str, u: float, v: float) -> None:
        """A point of the object being marked; the object is kept once it has all its points."""
        if self.pending and image != self.pending_image:
            raise BadInputError(f"the points of one {self.kind} are on one image: finish it on {self.pending_image} "
                                "(or Undo its points) before marking on another")
        self.pending.append((float(u), float(v)))
        self.pending_image = image
        if len(self.pending) == POINTS_PER_KIND[self.kind]:
            self.rows.append((image, self.kind, np.array(self.pending)))
            self.pending, self.pending_image = [], None

    def undo(self) -> None:
        """The last point: of the object being marked, else the last object's last one."""
        if not self.pending and self.rows:
            image, kind, pts = self.rows.pop()
            self.kind, self.pending, self.pending_image = kind, [tuple(p) for p in pts], image
        if self.pending:
            self.pending.pop()
            if not self.pending:
                self.pending_image = None

    def remove(self, index: int) -> None:
        del self.rows[index]

    def prompt(self) -> str:
        """What the next click marks."""
        k = len(self.pending)
        return f"Click the {self.kind}'s {POINT_NAMES[self.kind][k]} ({k + 1} of {POINTS_PER_KIND[self.kind]})."

    def points_on(self, image: str) -> tuple[np.ndarray, np.ndarray]:
        """The marked points on ``image`` (n, 2), and the pending object's there."""
        done = [p for name, _kind, pts in self.rows if name == image for p in pts]
        pending = self.pending if self.pending_image == image else []
        return np.asarray(done, dtype=float).reshape(-1, 2), np.asarray(pending, dtype=float).reshape(-1, 2)

    def csv_text(self) -> str:
        if not self.rows:
            raise BadInputError("nothing is marked yet: click the grasp points of the fibers you would grasp")
        return operator_csv_text(self.rows)

    def describe(self, row: tuple[str, str, np.ndarray]) -> str:
        image, kind, pts = row
        return f"{image}: {kind} at " + ", ".join(f"({u:.0f}, {v:.0f})" for u, v in pts)


class AnnotationDialog(QDialog):
    """The annotation tool (non-modal): clicks on the views while it is open are the operator's choices."""

    changed = Signal()  # the marks changed: the views redraw them

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Annotate grasp points")
        self.model = Annotations()
        self.images: list[str] = []  # the image each camera view shows (file names)
        self.saved_to: Path | None = None
        self.kind = QComboBox()
        self.kind.addItem("Fiber: its two grasp points", FIBER)
        self.kind.addItem("Bond: N, S on the primary, W on the secondary", BOND)
        self.kind.currentIndexChanged.connect(self._kind_changed)
        self.prompt = QLabel()
        self.prompt.setWordWrap(True)
        self.marked = QListWidget()
        self.undo_button = QPushButton("Undo last point")
        self.undo_button.clicked.connect(self.undo)
        self.remove_button = QPushButton("Remove selected")
        self.remove_button.clicked.connect(self.remove_selected)
        self.save_button = QPushButton("Save CSV…")
        self.save_button.setToolTip("the fibrobot evaluate CSV (image,u1,v1,u2,v2[,u3,v3])")
        self.save_button.clicked.connect(lambda: self.save())
        buttons = QHBoxLayout()
        for b in (self.undo_button, self.remove_button, self.save_button):
            buttons.addWidget(b)
        lay = QVBoxLayout(self)
        lay.addWidget(QLabel("Mark what you would grasp on the offline images: click the points on a view."))
        lay.addWidget(self.kind)
        lay.addWidget(self.prompt)
        lay.addWidget(self.marked, 1)
        lay.addLayout(buttons)
        self._refresh()

    def set_images(self, paths) -> None:
        """The offline images now in the views (one per view); the marks of earlier ones are kept."""
        self.images = [Path(p).name for p in paths]
        self._refresh()

    def click(self, view: int, u: float, v: float) -> None:
        if not 0 <= view < len(self.images):
            self.prompt.setText("This view shows no offline image: open images first (File > Open images).")
            return
        try:
            self.model.click(self.images[view], u, v)
        except BadInputError as exc:
            self.prompt.setText(str(exc))
            return
        self._refresh()

    def undo(self) -> None:
        self.model.undo()
        self.kind.blockSignals(True)
        self.kind.setCurrentIndex(self.kind.findData(self.model.kind))
        self.kind.blockSignals(False)
        self._refresh()

    def remove_selected(self) -> None:
        row = self.marked.currentRow()
        if 0 <= row < len(self.model.rows):
            self.model.remove(row)
            self._refresh()

    def save(self, path: str | Path | None = None) -> Path | None:
        """Write the CSV (asks where without ``path``); the path written, or None."""
        try:
            text = self.model.csv_text()
        except BadInputError as exc:
            self.prompt.setText(str(exc))
            return None
        if path is None:
            path, _ = QFileDialog.getSaveFileName(self, "Save the annotations (fibrobot evaluate CSV)",
                                                  "operator.csv", "CSV (*.csv)")
            if not path:
                return None
        try:
            write_text_atomically(Path(path), text)
        except (OSError, FibrobotError) as exc:
            self.prompt.setText(f"not saved: {exc}; choose another file")
            return None
        self.saved_to = Path(path)
        self.prompt.setText(f"{len(self.model.rows)} objects saved to {path}; fibrobot evaluate IMAGES --truth "
                            f"{Path(path).name} --um-per-px X scores the analysis against them.")
        return self.saved_to

    def points_on(self, image: str):
        return self.model.points_on(image)

    def _kind_changed(self) -> None:
        self.model.set_kind(self.kind.currentData())
        self._refresh()

    def _refresh(self) -> None:
        self.marked.clear()
        for row in self.model.rows:
            self.marked.addItem(self.model.describe(row))
        self.prompt.setText(self.model.prompt() if self.images else
                            "Open images first (File > Open images for offline analysis).")
        self.changed.emit()
