"""The force tests tab: the protocol and its parameters, the sample's metadata, Start and Abort, the live
force–displacement plot of the test running, and the tests of this session in a table.

Start asks the session for one cycle followed by the chosen test (``start`` signal); the live plot is fed
with the samples the test sends at each poll of its move (``add_samples``), redrawn at most 10 times a
second so the window stays responsive; a finished test adds its row (``add_result``)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QScrollArea,
    QSizePolicy,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from fibrobot_core.automation.force_tests import KINDS, MODE_OF_KIND, PARAMS_OF_KIND
from fibrobot_core.automation.sample_metadata import sample_metadata
from fibrobot_core.errors import FibrobotError
from fibrobot_gui.widgets.parameters_panel import ParametersPanel

REDRAW_S = 0.1  # the live plot redrawn at most this often
COLUMNS = (("kind", "kind"), ("failure mode", "failure_mode"), ("peak µN", "peak_force_uN"),
           ("stiffness N/m", "stiffness_N_per_m"), ("break at µm", "displacement_at_break_um"),
           ("work nJ", "work_to_break_nJ"), ("samples", "samples"), ("excluded", "excluded"))
TEXT_KEYS = ("pulp", "treatment", "batch", "conditioning", "notes")


class ForceTestPanel(QWidget):
    start = Signal(str, object, dict)  # kind, its params, the sample's metadata
    abort = Signal()
    exclude = Signal(int, str)  # a test's id in the record, the operator's reason
    check_sensors = Signal()  # tare, check against the reference, measure the rig's compliance

    def __init__(self, parent=None):
        super().__init__(parent)
        self.kind = QComboBox()
        self.kind.addItems(list(KINDS))
        self.start_button = QPushButton("Grasp and test")
        self.start_button.setToolTip("one cycle on the sample on the stage, then the test on what it grasped")
        self.abort_button = QPushButton("Abort test")
        self.abort_button.setEnabled(False)
        self.exclude_button = QPushButton("Exclude…")
        self.exclude_button.setToolTip("leave the selected test out of the statistics, with a reason (kept in the "
                                       "record)")
        self.exclude_button.setEnabled(False)
        self.check_button = QPushButton("Check sensors")
        self.check_button.setToolTip("before a session: tare the force sensors, push each gripper's closed jaw "
                                     "against the reference force sensor (its sensor checked, its give measured: "
                                     "subtracted from the tests' curves); kept in the run and the record")
        self.check_status = QLabel("sensors not checked this session")
        self.check_status.setWordWrap(True)
        self.message = QLabel("")  # one line under the buttons, the whole of it in its tooltip
        self.message.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.params_form = QFormLayout()
        self.editors: dict[str, QWidget] = {}
        params_box = QWidget()
        params_box.setLayout(self.params_form)
        self.sample: dict[str, QWidget] = {k: QLineEdit() for k in TEXT_KEYS}
        self.sample["humidity_percent"] = _spin(0.0, 100.0, 50.0, " %RH")
        self.sample["temperature_C"] = _spin(-20.0, 60.0, 23.0, " °C")
        sample_form = QFormLayout()
        for key, editor in self.sample.items():
            sample_form.addRow(key.replace("_", " "), editor)
        sample_box = QWidget()
        sample_box.setLayout(sample_form)

        self.plot = pg.PlotWidget()
        # plotted in SI (m, N) so that the axes take their own prefix: µm, µN or mN as the curve needs
        self.plot.setLabel("bottom", "displacement", units="m")
        self.plot.setLabel("left", "force", units="N")
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.curve = self.plot.plot([], [], pen=pg.mkPen("#4fc3f7", width=2))
        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels([c for c, _k in COLUMNS])
        self.table.verticalHeader().setVisible(False)

        tabs = QTabWidget()  # the protocol's parameters and the sample's metadata
        tabs.setDocumentMode(True)
        tabs.addTab(_scrolled(params_box), "Protocol")
        tabs.addTab(_scrolled(sample_box), "Sample")
        self.kind.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.kind.setMinimumContentsLength(8)
        forms = QWidget()  # one column: the test, Start and Abort over its parameters
        column = QVBoxLayout(forms)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.kind)
        column.addWidget(self.start_button)
        column.addWidget(self.abort_button)
        column.addWidget(self.exclude_button)
        column.addWidget(self.check_button)
        column.addWidget(self.check_status)
        column.addWidget(tabs, 1)
        curve_and_table = QSplitter(Qt.Orientation.Vertical)  # the curve over the table: the curve gets the width
        curve_and_table.addWidget(self.plot)
        curve_and_table.addWidget(self.table)
        curve_and_table.setStretchFactor(0, 3)
        curve_and_table.setStretchFactor(1, 1)
        split = QSplitter()
        for w in (forms, curve_and_table):
            split.addWidget(w)
        forms.setMaximumWidth(190)  # (no minimum widths: the window keeps its own at 1280 x 800)
        for w in (forms, curve_and_table):
            w.setMinimumWidth(60)
        self.plot.setMinimumHeight(60)
        self.table.setMinimumHeight(40)
        split.setStretchFactor(0, 0)
        split.setStretchFactor(1, 1)
        split.setSizes([190, 600])
        inner = QWidget()  # scrolled in a dock narrower than its content (the window fits 1024 x 700)
        lay = QVBoxLayout(inner)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.addWidget(self.message)
        lay.addWidget(split, 1)
        outer = QVBoxLayout(self)
        outer.setContentsMargins(0, 0, 0, 0)
        outer.addWidget(_scrolled(inner))

        self._d: list[np.ndarray] = []
        self._f: list[np.ndarray] = []
        self._drawn_at = 0.0
        self.results: list[dict] = []
        self.kind.currentTextChanged.connect(self._show_params)
        self.start_button.clicked.connect(self._start)
        self.abort_button.clicked.connect(self.abort.emit)
        self.exclude_button.clicked.connect(self._ask_exclusion)
        self.check_button.clicked.connect(self._check)
        self.table.itemSelectionChanged.connect(self._selection)
        self.ask_reason = _ask_reason  # (replaced in tests)
        self._show_params(self.kind.currentText())

    # -- the protocol's parameters -----------------------------------------------------------------
    def _show_params(self, kind: str) -> None:
        while self.params_form.rowCount():
            self.params_form.removeRow(0)
        self.editors = {}
        cls = PARAMS_OF_KIND[kind]
        defaults = cls()
        for f in dataclasses.fields(cls):
            editor = ParametersPanel._editor(f, getattr(defaults, f.name))
            unit = f.metadata.get("unit", "")
            self.params_form.addRow(_label(f.name) + (f" [{unit}]" if unit else ""), editor)
            self.editors[f.name] = editor

    def params(self):
        cls = PARAMS_OF_KIND[self.kind.currentText()]
        return cls(**{name: type(getattr(cls(), name))(e.value()) for name, e in self.editors.items()})

    def metadata(self) -> dict:
        values = {k: e.text() for k, e in self.sample.items() if isinstance(e, QLineEdit) and e.text().strip()}
        values.update({k: e.value() for k, e in self.sample.items() if isinstance(e, QDoubleSpinBox)})
        return sample_metadata(values).to_dict()

    def suit_mode(self, mode: str) -> None:
        """The test kinds the rig's mode can run are offered first (the others say which mode they need)."""
        for i, kind in enumerate(KINDS):
            if MODE_OF_KIND[kind] == mode:
                self.kind.setCurrentIndex(i)
                return

    # -- running ---------------------------------------------------------------------------------
    def _start(self) -> None:
        try:
            params, metadata = self.params(), self.metadata()
        except (FibrobotError, TypeError, ValueError) as exc:
            self._say(f"not started: {exc}")
            return
        self.clear_plot()
        self.running(True)
        self._say(f"{self.kind.currentText()}: grasping, then testing…")
        self.start.emit(self.kind.currentText(), params, metadata)

    def running(self, on: bool) -> None:
        self.start_button.setEnabled(not on)
        self.check_button.setEnabled(not on)
        self.abort_button.setEnabled(on)

    def _check(self) -> None:
        self.running(True)
        self._say("sensor check: tares, then each gripper pushed against the reference…")
        self.check_sensors.emit()

    def checked(self, check: dict | None, why: str | None = None) -> None:
        """A sensor check's document (None: it did not run, ``why``)."""
        self.running(False)
        if check is None:
            self._say(f"sensor check not done: {why}")
            return
        parts = [f"{g['gripper']} {1e3 * g['compliance_um_per_uN']:.3f} nm/µN"
                 + ("" if g.get("sensor_ratio") is None else f" (sensor ×{g['sensor_ratio']:.3f})")
                 for g in check.get("grippers", ())]
        off = [g["gripper"] for g in check.get("grippers", ())
               if g.get("sensor_ratio") is not None and abs(g["sensor_ratio"] - 1.0) > 0.03]
        failed = check.get("failed") or {}
        text = (f"checked {check['created'][11:16]} UTC: " + ", ".join(parts)
                + (f"; not measured: {', '.join(failed)}" if failed else "")
                + (f"; {', '.join(off)}: sensor off the reference, calibrate it" if off else ""))
        self.check_status.setText(text)
        self.check_status.setToolTip(text + "".join(f"\n{g}: {why}" for g, why in failed.items()))
        self._say("sensor check done: its compliance is subtracted from the tests' curves from now on")

    def clear_plot(self) -> None:
        self._d, self._f = [], []
        self.curve.setData([], [])

    def add_samples(self, displacement_um, force_uN) -> None:
        self._d.append(np.asarray(displacement_um, dtype=float))
        self._f.append(np.asarray(force_uN, dtype=float))
        now = time.monotonic()
        if now - self._drawn_at >= REDRAW_S:
            self._drawn_at = now
            self.redraw()

    def redraw(self) -> None:
        if self._d:
            self.curve.setData(np.concatenate(self._d) * 1e-6, np.concatenate(self._f) * 1e-6)  # µm, µN -> m, N

    def add_result(self, test: dict | None, outcome: str = "", cause: str | None = None) -> None:
        self.running(False)
        self.redraw()
        if test is None:
            self._say(f"no test: the cycle ended {outcome}" + (f" ({cause})" if cause else ""))
            return
        self.results.append(test)
        row = self.table.rowCount()
        self.table.insertRow(row)
        for col, (_h, key) in enumerate(COLUMNS):
            v = test.get(key)
            text = "" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
            self.table.setItem(row, col, QTableWidgetItem(text))
        self.table.resizeColumnsToContents()
        self.table.scrollToBottom()
        peak = test.get("peak_force_uN")
        self._say(f"{test['kind']}: {test['failure_mode']}" + (f", peak {peak:.0f} µN" if peak else "")
                             + f" — {test.get('why') or ''}")

    def _say(self, text: str) -> None:
        self.message.setText(text)
        self.message.setToolTip(text)

    # -- the operator's exclusion ---------------------------------------------------------------------
    def _selected(self) -> dict | None:
        rows = {i.row() for i in self.table.selectedItems()}
        return self.results[rows.pop()] if len(rows) == 1 else None

    def _selection(self) -> None:
        test = self._selected()
        self.exclude_button.setEnabled(test is not None and test.get("id") is not None and not test.get("excluded"))

    def _ask_exclusion(self) -> None:
        test = self._selected()
        if test is None or test.get("id") is None:
            return
        reason = self.ask_reason(self, test)
        if reason and reason.strip():
            self.exclude.emit(int(test["id"]), reason.strip())

    def excluded(self, test_id: int, reason: str) -> None:
        for row, test in enumerate(self.results):
            if test.get("id") == test_id:
                test["excluded"] = reason
                self.table.setItem(row, len(COLUMNS) - 1, QTableWidgetItem(reason))
                self._say(f"test {test_id} excluded from the statistics: {reason}")
        self._selection()

    def failed(self, why: str) -> None:
        self.running(False)
        self._say(f"not done: {why}")


UNIT_SUFFIXES = ("_um_s", "_per_s", "_um", "_uN", "_hz", "_s")


def _label(name: str) -> str:
    """A field's name as a label, its unit suffix left to the unit shown beside it."""
    for suffix in UNIT_SUFFIXES:
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return name.replace("_", " ")


def _scrolled(widget: QWidget) -> QScrollArea:
    area = QScrollArea()
    area.setWidget(widget)
    area.setWidgetResizable(True)
    return area


def _ask_reason(parent, test: dict) -> str | None:
    from PySide6.QtWidgets import QInputDialog

    text, ok = QInputDialog.getText(parent, "Exclude the test", f"Why leave this {test['kind']} test "
                                    f"({test['failure_mode']}) out of the statistics?")
    return text if ok else None


def _spin(lo: float, hi: float, value: float, suffix: str) -> QDoubleSpinBox:
    e = QDoubleSpinBox()
    e.setRange(lo, hi)
    e.setDecimals(1)
    e.setValue(value)
    e.setSuffix(suffix)
    return e
