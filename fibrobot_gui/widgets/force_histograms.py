"""The Histograms tab: the handled fibers' histograms (the results panel's), or one quantity of one kind of
force test, chosen in two lists.

The tests are this session's (each ``test_done``, as the Tests tab lists them; an operator's exclusion marks
its test), or those of a run folder opened (read back from its cycles.jsonl), until the next cycle brings back
this session's, as the results table does.  Which tests count is :mod:`fibrobot_gui.force_quantities`': a
break quantity counts the tests that broke, stacks those that did not break in orange (the most they held)
and leaves out the breaks at the jaw, the unclear tests and the operator's exclusions; the line over the plot
says how many of each."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRect, Qt
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QSizePolicy, QStackedWidget, QVBoxLayout, QWidget

from fibrobot_core.automation.force_tests import KINDS
from fibrobot_gui.force_quantities import QuantityHistogram, axis_label, histogram, note, quantities

FIBERS = "handled fibers"
COUNTED_BRUSH = (80, 160, 230)  # (as the fibers' histograms)
CENSORED_BRUSH = (255, 167, 38)  # orange: did not break, the most it held


class HistogramsTab(QWidget):
    def __init__(self, fibers: QWidget, parent=None):
        """``fibers``: the handled fibers' histograms (shown for "handled fibers")."""
        super().__init__(parent)
        self.what = QComboBox()
        self.what.addItem(FIBERS, None)
        for kind in KINDS:
            self.what.addItem(f"{kind} tests", kind)
        self.quantity = QComboBox()
        self.quantity.setToolTip("the quantity of the chosen kind of test drawn")
        for combo in (self.what, self.quantity):  # (the results dock is narrow at 1024 x 700)
            combo.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
            combo.setMinimumContentsLength(3)
            combo.setMinimumWidth(50)  # (the tab no wider at its narrowest than the table beside it)
            combo.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.note = FittedNote()  # what the plot counts and leaves out; the whole of it in its tooltip
        self.plot = pg.PlotWidget()
        self.plot.setLabel("left", "tests")
        self.plot.getAxis("bottom").enableAutoSIPrefix(False)  # (the unit the label says, never scaled again)
        self.plot.showGrid(x=False, y=True, alpha=0.3)
        self.plot.setMinimumSize(60, 60)

        tests_page = QWidget()
        page = QVBoxLayout(tests_page)
        page.setContentsMargins(0, 0, 0, 0)
        page.setSpacing(2)
        page.addWidget(self.note)
        page.addWidget(self.plot, 1)
        self.stack = QStackedWidget()
        self.stack.addWidget(fibers)
        self.stack.addWidget(tests_page)
        row = QHBoxLayout()
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(self.what, 1)
        row.addWidget(self.quantity, 1)
        column = QVBoxLayout(self)
        column.setContentsMargins(2, 2, 2, 2)
        column.setSpacing(2)
        column.addLayout(row)
        column.addWidget(self.stack, 1)

        self.tests: list[dict] = []  # this session's, as test_done gave them (copies: an exclusion marks them)
        self.opened: list[dict] | None = None  # a run folder's, while it is shown
        self.shown: QuantityHistogram | None = None  # what the plot draws
        self.what.currentIndexChanged.connect(self._kind_chosen)
        self.quantity.currentIndexChanged.connect(lambda _i: self.redraw())
        self._kind_chosen()

    # -- what is shown ---------------------------------------------------------------------------------
    @property
    def kind(self) -> str | None:
        """The test kind chosen (None: the handled fibers)."""
        return self.what.currentData()

    @property
    def shown_tests(self) -> list[dict]:
        return self.tests if self.opened is None else self.opened

    def choose(self, kind: str | None, key: str | None = None) -> None:
        """``kind``'s histogram of ``key`` (None: its first quantity); ``kind`` None: the handled fibers."""
        self.what.setCurrentIndex(self.what.findData(kind))
        if key is not None:
            i = self.quantity.findData(key)
            if i < 0:
                raise KeyError(f"{kind} tests offer no {key!r} (now: {self._offered()})")
            self.quantity.setCurrentIndex(i)

    def _offered(self) -> list[str]:
        return [self.quantity.itemData(i) for i in range(self.quantity.count())]

    # -- the tests -------------------------------------------------------------------------------------
    def add_test(self, test: dict | None, outcome: str = "", cause: str | None = None) -> None:
        """A test done (the session's ``test_done``; None: no test ran): this session's tests are shown again."""
        if test is None:
            return
        self.tests.append(dict(test))
        self.opened = None
        self._refresh()

    def excluded(self, test_id: int, reason: str) -> None:
        """The operator's exclusion of test ``test_id`` (the session's ``test_excluded``)."""
        for t in self.tests:
            if t.get("id") == test_id:
                t["excluded"] = reason
        self._refresh()

    def show_run(self, tests: list[dict] | None) -> None:
        """A run folder's tests shown (None: this session's again)."""
        self.opened = None if tests is None else [dict(t) for t in tests]
        self._refresh()

    # -- drawing ---------------------------------------------------------------------------------------
    def _refresh(self) -> None:
        for i in range(1, self.what.count()):
            kind = self.what.itemData(i)
            n = sum(1 for t in self.shown_tests if t.get("kind") == kind)
            self.what.setItemText(i, f"{kind} tests ({n})" if n else f"{kind} tests")
        self._offer_quantities()
        self.redraw()

    def _kind_chosen(self, _index: int = 0) -> None:
        self.stack.setCurrentIndex(0 if self.kind is None else 1)
        self.quantity.setVisible(self.kind is not None)
        self._offer_quantities()
        self.redraw()

    def _offer_quantities(self) -> None:
        if self.kind is None:
            return
        offered = quantities(self.kind, self.shown_tests)
        keep = self.quantity.currentData()
        if [q.key for q in offered] == self._offered():
            return
        self.quantity.blockSignals(True)
        self.quantity.clear()
        for q in offered:
            self.quantity.addItem(q.name, q.key)
            self.quantity.setItemData(self.quantity.count() - 1, axis_label(q), Qt.ItemDataRole.ToolTipRole)
        self.quantity.setCurrentIndex(max(0, self.quantity.findData(keep)))
        self.quantity.blockSignals(False)

    def redraw(self) -> None:
        self.plot.clear()
        self.shown = None
        if self.kind is None or self.quantity.currentData() is None:
            return
        h = self.shown = histogram(self.shown_tests, self.kind, self.quantity.currentData())
        self.plot.setLabel("bottom", axis_label(h.quantity))
        self.note.set_texts(note(h), note(h, short=True))
        self.note.setToolTip(f"{self.kind} tests, {axis_label(h.quantity)}: {note(h)}" + (
            ".  Orange: tests that did not break (a slip, the pull's limit, a bond-shear test's fiber broke "
            "first): the most they held, a lower bound" if h.quantity.breaks else ""))
        left = self.plot.getAxis("left")
        if not len(h.edges):
            left.setTickSpacing()
            return
        x0, x1 = h.edges[:-1], h.edges[1:]
        self.plot.addItem(pg.BarGraphItem(x0=x0, x1=x1, height=h.counted, brush=COUNTED_BRUSH, pen=(20, 40, 60)))
        if h.n_censored:
            self.plot.addItem(pg.BarGraphItem(x0=x0, x1=x1, y0=h.counted, height=h.censored, brush=CENSORED_BRUSH,
                                              pen=(90, 50, 0)))
        top = int(np.max(h.counted + h.censored))
        step = max(1, math.ceil(top / 4))  # whole tests on the count axis
        left.setTickSpacing(step, step)
        self.plot.setYRange(0, top, padding=0.08)
        self.plot.setXRange(float(h.edges[0]), float(h.edges[-1]), padding=0.05)


class FittedNote(QLabel):
    """A line of text over the plot: the whole of it when it takes at most two lines, else its short form."""

    def __init__(self):
        super().__init__("")
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)  # (never widening the dock)
        self.setWordWrap(True)
        self.texts = ("", "")

    def set_texts(self, full: str, short: str) -> None:
        self.texts = (full, short)
        self._fit()

    def resizeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        super().resizeEvent(event)
        self._fit()

    def _fit(self) -> None:
        full, short = self.texts
        fm = self.fontMetrics()
        used = fm.boundingRect(QRect(0, 0, max(1, self.width()), 10000), Qt.TextFlag.TextWordWrap, full)
        text = full if used.height() <= 2 * fm.lineSpacing() else short
        if text != self.text():
            self.setText(text)
