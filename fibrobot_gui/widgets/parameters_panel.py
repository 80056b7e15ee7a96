"""The vision parameters as a tree bound to the core's typed parameter sets:
each with its unit, range and meaning (tooltip); Apply checks them (the
core's message names a bad field), presets load and save as TOML, Reset
puts back the defaults."""

from __future__ import annotations

import dataclasses

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGridLayout,
    QLabel,
    QPushButton,
    QSpinBox,
    QTreeWidget,
    QTreeWidgetItem,
    QWidget,
)

from fibrobot_core.errors import ParameterError
from fibrobot_core.params import load_params, params_from_mapping, params_to_mapping, save_params


class ParametersPanel(QWidget):
    applied = Signal(object)  # the new parameter set

    def __init__(self, params_type: type, parent=None):
        super().__init__(parent)
        self.params_type = params_type
        g = QGridLayout(self)
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(["parameter", "value", "unit"])
        self.tree.setColumnWidth(0, 200)
        g.addWidget(self.tree, 0, 0, 1, 4)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        g.addWidget(self.message, 1, 0, 1, 4)
        buttons = [("Apply", self.apply), ("Load preset…", self.load), ("Save preset…", self.save),
                   ("Reset to defaults", self.reset)]
        for k, (text, fn) in enumerate(buttons):  # two by two: the dock stays narrow
            b = QPushButton(text)
            b.clicked.connect(lambda _c=False, fn=fn: fn())
            g.addWidget(b, 2 + k // 2, 2 * (k % 2), 1, 2)
        self.editors: dict[tuple[str, str], QWidget] = {}
        self.show_params(params_type())

    def show_params(self, params) -> None:
        self.tree.clear()
        self.editors.clear()
        for section in dataclasses.fields(params):
            value = getattr(params, section.name)
            if not dataclasses.is_dataclass(value):
                continue
            node = QTreeWidgetItem([section.name])
            self.tree.addTopLevelItem(node)
            for f in dataclasses.fields(value):
                item = QTreeWidgetItem([f.name, "", f.metadata.get("unit", "")])
                item.setToolTip(0, f.metadata.get("doc", ""))
                node.addChild(item)
                editor = self._editor(f, getattr(value, f.name))
                self.tree.setItemWidget(item, 1, editor)
                self.editors[(section.name, f.name)] = editor
            node.setExpanded(True)

    @staticmethod
    def _editor(f: dataclasses.Field, value):
        meta = f.metadata
        if isinstance(value, bool):
            e = QCheckBox()
            e.setChecked(value)
        elif meta.get("choices"):
            e = QComboBox()
            e.addItems(list(meta["choices"]))
            e.setCurrentText(str(value))
        elif isinstance(value, int):
            e = QSpinBox()
            e.setRange(int(meta.get("min") if meta.get("min") is not None else -10**9),
                       int(meta.get("max") if meta.get("max") is not None else 10**9))
            e.setValue(value)
        else:
            e = QDoubleSpinBox()
            e.setDecimals(3)
            e.setRange(float(meta.get("min") if meta.get("min") is not None else -1e9),
                       float(meta.get("max") if meta.get("max") is not None else 1e9))
            e.setValue(float(value))
        e.setToolTip(meta.get("doc", ""))
        return e

    def values(self) -> dict:
        out: dict = {}
        for (section, name), e in self.editors.items():
            if isinstance(e, QCheckBox):
                v = e.isChecked()
            elif isinstance(e, QComboBox):
                v = e.currentText()
            else:
                v = e.value()
            out.setdefault(section, {})[name] = v
        return out

    def current(self):
        return params_from_mapping(self.params_type, self.values())

    def apply(self):
        try:
            params = self.current()
        except ParameterError as exc:
            self.message.setText(f"not applied: {exc}")
            return None
        self.message.setText("applied")
        self.applied.emit(params)
        return params

    def reset(self) -> None:
        self.show_params(self.params_type())
        self.message.setText("defaults (not applied yet)")

    def save(self, path: str | None = None) -> None:
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getSaveFileName(self, "Save preset", "vision.toml", "TOML (*.toml)")
            if not path:
                return
        try:
            save_params(self.current(), path)
            self.message.setText(f"saved to {path}")
        except ParameterError as exc:
            self.message.setText(f"not saved: {exc}")

    def load(self, path: str | None = None) -> None:
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getOpenFileName(self, "Load preset", "", "TOML (*.toml)")
            if not path:
                return
        try:
            self.show_params(load_params(self.params_type, path))
            self.message.setText(f"loaded {path} (not applied yet)")
        except ParameterError as exc:
            self.message.setText(f"not loaded: {exc}")


def as_mapping(params) -> dict:
    return params_to_mapping(params)
