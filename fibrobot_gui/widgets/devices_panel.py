"""Devices: each controller's connection, every axis's live position (µm,
degrees), jogging (buttons with a step size, or the keyboard: arrows move
the chosen manipulator in x / y, Page Up / Down in z), absolute moves,
gripper open / close; zoom, focus, backlight, exposure and gain.  Every
move goes through the core, which checks it against the soft limits and
keep-out zones first."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QGridLayout,
    QGroupBox,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QWidget,
)

from fibrobot_core.zoom import same_zoom

STEPS = ("1", "10", "100", "1000")
JOG_KEYS = {Qt.Key.Key_Left: ("x", -1), Qt.Key.Key_Right: ("x", 1), Qt.Key.Key_Up: ("y", -1),
            Qt.Key.Key_Down: ("y", 1), Qt.Key.Key_PageUp: ("z", 1), Qt.Key.Key_PageDown: ("z", -1)}


class DevicesPanel(QWidget):
    jog = Signal(str, float)  # axis, step (µm or deg)
    move_to = Signal(str, float)  # axis, target
    gripper = Signal(str, bool)  # gripper, open
    reconnect = Signal()
    imaging = Signal(dict)  # one setting changed: zoom, focus_steps, exposure_us, gain_db or backlight_percent

    def __init__(self, parent=None):
        super().__init__(parent)
        g = QGridLayout(self)
        self.connection = QLabel("controllers: -")
        self.connection.setWordWrap(True)  # the controllers' and cameras' states must not widen the dock
        g.addWidget(self.connection, 0, 0, 1, 4)
        self.table = QTableWidget(0, 2)
        self.table.setHorizontalHeaderLabels(["axis", "position (µm / deg)"])
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.verticalHeader().setVisible(False)
        g.addWidget(self.table, 1, 0, 1, 4)
        self.axis = QComboBox()
        self.step = QComboBox()
        self.step.addItems(STEPS)
        self.step.setCurrentText("100")
        minus, plus = QPushButton("−"), QPushButton("+")
        g.addWidget(QLabel("jog"), 2, 0)
        g.addWidget(self.axis, 2, 1)
        g.addWidget(self.step, 2, 2)
        row = QGridLayout()
        row.addWidget(minus, 0, 0)
        row.addWidget(plus, 0, 1)
        g.addLayout(row, 2, 3)
        self.target = QDoubleSpinBox()
        self.target.setRange(-20000.0, 20000.0)
        self.target.setDecimals(2)
        go = QPushButton("Go to")
        g.addWidget(self.target, 3, 1, 1, 2)
        g.addWidget(go, 3, 3)
        self.which_gripper = QComboBox()
        self.which_gripper.addItems(["N", "S", "W"])
        open_b, close_b = QPushButton("Open"), QPushButton("Close")
        g.addWidget(QLabel("gripper"), 4, 0)
        g.addWidget(self.which_gripper, 4, 1)
        g.addWidget(open_b, 4, 2)
        g.addWidget(close_b, 4, 3)
        rec = QPushButton("Reconnect")
        g.addWidget(rec, 5, 3)
        g.addWidget(self._imaging_box(), 6, 0, 1, 4)
        minus.clicked.connect(lambda: self.jog.emit(self.axis.currentText(), -float(self.step.currentText())))
        plus.clicked.connect(lambda: self.jog.emit(self.axis.currentText(), float(self.step.currentText())))
        go.clicked.connect(lambda: self.move_to.emit(self.axis.currentText(), self.target.value()))
        open_b.clicked.connect(lambda: self.gripper.emit(self.which_gripper.currentText(), True))
        close_b.clicked.connect(lambda: self.gripper.emit(self.which_gripper.currentText(), False))
        rec.clicked.connect(self.reconnect)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)

    def _imaging_box(self) -> QGroupBox:
        box = QGroupBox("optics and light")
        g = QGridLayout(box)

        def spin(row, col, label, lo, hi, decimals, unit, key):
            w = QDoubleSpinBox()
            w.setRange(lo, hi)
            w.setDecimals(decimals)
            w.setSuffix(f" {unit}" if unit else "")
            w.setKeyboardTracking(False)  # one command per value entered, not per key typed
            w.valueChanged.connect(lambda v, key=key: self.imaging.emit({key: v}))
            g.addWidget(QLabel(label), row, col)
            g.addWidget(w, row, col + 1)
            return w
        self.zoom = spin(0, 0, "zoom", 0.58, 7.0, 2, "X", "zoom")
        self.focus = spin(0, 2, "focus", 0, 1_000_000, 0, "steps", "focus_steps")
        self.backlight = spin(1, 0, "backlight", 0, 100, 0, "%", "backlight_percent")
        self.exposure = spin(1, 2, "exposure", 10, 10_000_000, 0, "µs", "exposure_us")
        self.gain = spin(2, 0, "gain", 0, 40, 1, "dB", "gain_db")
        self.scale = QLabel("")
        g.addWidget(self.scale, 2, 2, 1, 2)
        return box

    def set_imaging(self, state: dict) -> None:
        """The optics' and cameras' settings as the worker read them back (no command sent)."""
        self.state = dict(state)  # the last read (the calibration wizard's zoom starts from it)
        pairs = [(self.zoom, "zoom"), (self.focus, "focus_steps"), (self.backlight, "backlight_percent"),
                 (self.exposure, "exposure_us"), (self.gain, "gain_db")]
        if "zoom_range" in state:
            self.zoom.blockSignals(True)
            self.zoom.setRange(*state["zoom_range"])
            self.zoom.blockSignals(False)
        for w, key in pairs:
            w.setEnabled(key in state)
            w.blockSignals(True)
            if key in state:
                w.setSpecialValueText("")
                w.setValue(float(state[key]))
            else:  # not on this rig (e.g. no motorized zoom): said, not a made-up value
                w.setSpecialValueText("none")
                w.setValue(w.minimum())
            w.blockSignals(False)
        if "um_per_px" in state:
            warn = not same_zoom(state["zoom"], state["calibrated_zoom"])
            self.scale.setText(f"{state['um_per_px']:.3f} µm/px" + (
                f"  (calibrated at {state['calibrated_zoom']:g}X)" if warn else ""))
            self.scale.setStyleSheet("color: #c0392b" if warn else "")

    def set_positions(self, positions: dict) -> None:
        names = sorted(positions)
        if [self.axis.itemText(i) for i in range(self.axis.count())] != names:
            current = self.axis.currentText()
            self.axis.clear()
            self.axis.addItems(names)
            if current in names:
                self.axis.setCurrentText(current)
        self.table.setRowCount(len(names))
        unknown = getattr(self, "unreferenced", set())
        for i, k in enumerate(names):
            self.table.setItem(i, 0, QTableWidgetItem(k))
            # an unreferenced axis reads 0 wherever it stands: its number is not a position
            self.table.setItem(i, 1, QTableWidgetItem("not referenced" if k in unknown else f"{positions[k]:.2f}"))

    def set_unreferenced(self, names) -> None:
        """The axes whose positions are unknown (Rig > Reference): shown as such, not as a number."""
        self.unreferenced = set(names)

    def set_connections(self, states: dict[str, bool]) -> None:
        self._controllers = "controllers: " + ", ".join(
            f"{k} {'connected' if ok else 'LOST'}" for k, ok in sorted(states.items()))
        self._show_state()

    def set_frame_counts(self, counts: dict[str, dict[str, int]]) -> None:
        """Each camera's stale frames (exposed before the last move settled: discarded) and dropped ones."""
        self._cameras = "\n".join(f"{name}: {c['stale']} stale, {c['dropped']} dropped frames"
                                   for name, c in counts.items())
        self._show_state()

    def _show_state(self) -> None:
        lines = [getattr(self, "_controllers", "controllers: -"), getattr(self, "_cameras", "")]
        self.connection.setText("\n".join(line for line in lines if line))

    def jog_key(self, key) -> bool:
        """Arrows: x / y of the manipulator of the chosen axis; Page Up / Down: its z.  True: jogged."""
        name = self.axis.currentText().split(".")[0]
        if name in ("N", "S", "W") and key in JOG_KEYS:
            axis, sign = JOG_KEYS[key]
            self.jog.emit(f"{name}.{axis}", sign * float(self.step.currentText()))
            return True
        return False

    def keyPressEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        if not self.jog_key(event.key()):
            super().keyPressEvent(event)
