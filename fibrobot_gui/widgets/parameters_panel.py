"""The parameter tree (every set the cycles run with: vision, the grasp rules of
each mode, the 3D reconstruction, the motion) bound to the core's typed parameter
sets: each field with its unit, range and meaning (tooltip); Apply checks them
(the core's message names a bad field); presets (one per fiber type: named TOML
files, the shipped ones and the lab's) load and save; files load and save as
TOML; Reset puts back the defaults."""

from __future__ import annotations

import dataclasses
from pathlib import Path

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
from fibrobot_core.params import (
    load_params,
    merged,
    params_from_mapping,
    params_to_mapping,
    save_params,
    table_summary,
)


class ParametersPanel(QWidget):
    applied = Signal(object)  # the new parameter set

    def __init__(self, params_type: type, parent=None, presets_dir: str | Path | None = None):
        """``params_type``: the tree shown (the station's RunParams); ``presets_dir``: the lab's presets
        folder (the data folder's ``presets/``; None: the shipped presets only, nothing saved as one)."""
        super().__init__(parent)
        self.params_type = params_type
        self.presets_dir = None if presets_dir is None else Path(presets_dir)
        g = QGridLayout(self)
        self.preset = QComboBox()  # (its own row, as narrow as the buttons: the dock stays narrow)
        self.preset.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.preset.setMinimumContentsLength(12)
        self.preset.setToolTip("the presets: one per fiber type and gripper (shipped, and the lab's in the data "
                               "folder's presets/); Use preset shows its values, Apply puts them in force")
        g.addWidget(self.preset, 0, 0, 1, 4)
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(["parameter", "value", "unit", "range"])
        self.tree.setColumnWidth(0, 200)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        g.addWidget(self.tree, 2, 0, 1, 4)
        g.addWidget(self.message, 3, 0, 1, 4)
        rows = {1: [("Use preset", self.load_preset), ("Save as preset…", self.save_preset)],
                4: [("Apply", self.apply), ("Reset to defaults", self.reset)],
                5: [("Load file…", self.load), ("Save file…", self.save)]}
        for row, pair in rows.items():  # two by two: the dock stays narrow
            for col, (text, fn) in enumerate(pair):
                b = QPushButton(text)
                b.clicked.connect(lambda _c=False, fn=fn: fn())
                g.addWidget(b, row, 2 * col, 1, 2)
        self.editors: dict[tuple[str, str], QWidget] = {}
        self.refresh_presets()
        self.show_params(params_type())

    # -- the tree ---------------------------------------------------------------------
    def show_params(self, params) -> None:
        """Show ``params``: the whole tree, or a part of it (a VisionParams: the motion stays as shown)."""
        if params is None:
            params = self.params_type()
        elif not isinstance(params, self.params_type):
            names = {f.name for f in dataclasses.fields(self.params_type)}
            given = {k: v for k, v in params_to_mapping(params).items() if k in names}
            params = params_from_mapping(self.params_type, merged(self.values(), given))
        self.tree.clear()
        self.editors.clear()
        for section in dataclasses.fields(params):
            value = getattr(params, section.name)
            if not dataclasses.is_dataclass(value):
                continue
            node = QTreeWidgetItem([section.name])
            node.setToolTip(0, table_summary(type(value)))
            self.tree.addTopLevelItem(node)
            for f in dataclasses.fields(value):
                item = QTreeWidgetItem([f.name, "", f.metadata.get("unit", ""), _range(f)])
                item.setToolTip(0, f.metadata.get("doc", ""))
                node.addChild(item)
                editor = self._editor(f, getattr(value, f.name))
                self.tree.setItemWidget(item, 1, editor)
                self.editors[(section.name, f.name)] = editor
            node.setExpanded(section.name not in ("measure", "skeleton", "illumination"))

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
        self.message.setText("applied: the next cycle runs with these")
        self.applied.emit(params)
        return params

    def reset(self) -> None:
        self.show_params(self.params_type())
        self.message.setText("defaults (not applied yet)")

    # -- presets ------------------------------------------------------------------------
    def refresh_presets(self) -> None:
        from fibrobot_core.automation.presets import preset_files, preset_summary

        chosen = self.preset.currentText()
        self.preset.clear()
        for name, path in preset_files(self.presets_dir).items():
            self.preset.addItem(name)
            self.preset.setItemData(self.preset.count() - 1, preset_summary(path), 3)  # (Qt.ToolTipRole)
        if chosen:
            self.preset.setCurrentText(chosen)

    def load_preset(self, name: str | None = None) -> None:
        """Show the preset ``name`` (default: the one chosen): its values over the defaults, not applied yet."""
        from fibrobot_core.automation.presets import load_run_params

        name = name or self.preset.currentText()
        if not name:
            self.message.setText("no preset to use")
            return
        try:
            self.show_params(load_run_params(preset=name, lab_dir=self.presets_dir))
        except ParameterError as exc:
            self.message.setText(f"not loaded: {exc}")
            return
        self.preset.setCurrentText(name)
        self.message.setText(f"preset {name} (not applied yet)")

    def save_preset(self, name: str | None = None) -> Path | None:
        """The values shown saved as the lab's preset ``name`` (asked for when None)."""
        from fibrobot_core.automation.presets import save_preset

        if self.presets_dir is None:
            self.message.setText("not saved: no data folder for the lab's presets")
            return None
        if name is None:
            from PySide6.QtWidgets import QInputDialog

            name, ok = QInputDialog.getText(self, "Save as preset", "Preset name (e.g. dry-softwood-lab2):",
                                            text=self.preset.currentText())
            if not ok or not name:
                return None
        try:
            path = save_preset(self.current(), name, self.presets_dir)
        except ParameterError as exc:
            self.message.setText(f"not saved: {exc}")
            return None
        self.refresh_presets()
        self.preset.setCurrentText(name)
        self.message.setText(f"saved as preset {name} ({path})")
        return path

    # -- files ----------------------------------------------------------------------------
    def save(self, path: str | None = None) -> None:
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getSaveFileName(self, "Save parameters", "params.toml", "TOML (*.toml)")
            if not path:
                return
        try:
            save_params(self.current(), path)
            self.message.setText(f"saved to {path}")
        except (ParameterError, OSError) as exc:
            self.message.setText(f"not saved: {exc}")

    def load(self, path: str | None = None) -> None:
        """A parameter file's values over the defaults (what it leaves out keeps its default), not applied yet."""
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getOpenFileName(self, "Load parameters", "", "TOML (*.toml)")
            if not path:
                return
        try:
            self.show_params(load_params(self.params_type, path))
            self.message.setText(f"loaded {path} (not applied yet)")
        except ParameterError as exc:
            self.message.setText(f"not loaded: {exc}")


def _range(f: dataclasses.Field) -> str:
    meta = f.metadata
    if meta.get("choices"):
        return ", ".join(meta["choices"])
    lo, hi = meta.get("min"), meta.get("max")
    if lo is None and hi is None:
        return ""
    return f"{'-inf' if lo is None else format(lo, 'g')} .. {'inf' if hi is None else format(hi, 'g')}"


def as_mapping(params) -> dict:
    return params_to_mapping(params)
