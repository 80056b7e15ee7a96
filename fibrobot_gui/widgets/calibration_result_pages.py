"""The calibration wizard's last two pages: the run's result (reprojection residuals per camera,
the validation error, the rejected points to accept or redo) and the tip and save page (the
marker-to-tip offset against the previous calibration's, the store's history)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtWidgets import QHBoxLayout, QLabel, QListWidget, QPushButton, QVBoxLayout, QWizardPage

from fibrobot_gui.widgets.calibration_job import residuals_of

INLIER_BRUSH = (80, 200, 120)
REJECTED_BRUSH = (240, 60, 60)


class ResultPage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Result")
        lay = QVBoxLayout(self)
        self.text = QLabel("")
        self.text.setWordWrap(True)
        self.plots = pg.GraphicsLayoutWidget()
        self.residual_plots, self.residual_items = [], []
        for k in range(len(wizard.session.state.cameras)):
            plot = self.plots.addPlot(row=0, col=k, title=f"camera {k + 1}: reprojection residual")
            plot.setLogMode(y=True)
            plot.setLabel("left", "residual (px, log scale)")
            plot.getAxis("left").enableAutoSIPrefix(False)  # "mpx" or "x0.001" read badly
            plot.setLabel("bottom", "calibration point")
            plot.showGrid(y=True, alpha=0.3)
            plot.addLegend(offset=(-5, -5), brush=(0, 0, 0, 200))  # bottom right, over the points readable
            kept = pg.PlotDataItem([], [], pen=None, symbol="o", symbolSize=6, symbolPen=None,
                                   symbolBrush=INLIER_BRUSH, name="kept")
            rejected = pg.PlotDataItem([], [], pen=None, symbol="x", symbolSize=11,
                                       symbolPen=pg.mkPen(REJECTED_BRUSH, width=2), symbolBrush=REJECTED_BRUSH,
                                       name="rejected")
            plot.addItem(kept)
            plot.addItem(rejected)
            self.residual_plots.append(plot)
            self.residual_items.append({"inliers": kept, "rejected": rejected})
        self.validation_plot = self.plots.addPlot(row=0, col=len(self.residual_plots),
                                                  title="validation: position error")
        self.validation_plot.setLabel("left", "error", units="µm")
        self.validation_plot.setLabel("bottom", "validation point")
        self.validation_plot.getAxis("left").enableAutoSIPrefix(False)
        self.validation_item = pg.PlotDataItem([], [], pen=None, symbol="o", symbolSize=5, symbolPen=None,
                                               symbolBrush=(190, 120, 255))
        self.validation_plot.addItem(self.validation_item)
        self.rejected_text = QLabel("")
        self.rejected_text.setWordWrap(True)
        row = QHBoxLayout()
        self.accept_button = QPushButton("Accept without the rejected points")
        self.accept_button.clicked.connect(self.accept_rejected)
        self.redo_button = QPushButton("Redo the run")
        self.redo_button.clicked.connect(self.wiz.redo)
        row.addWidget(self.accept_button)
        row.addWidget(self.redo_button)
        row.addStretch(1)
        lay.addWidget(self.text)
        lay.addWidget(self.plots, 1)
        lay.addWidget(self.rejected_text)
        lay.addLayout(row)
        self.accepted = False
        self.residuals: list[dict] = []

    def initializePage(self) -> None:  # noqa: N802
        cal, error = self.wiz.result
        self.accepted = False
        self.residuals = []
        if cal is None:
            self.text.setText(f"The run failed: {error}")
            return
        scale = f" (zoom {cal.zoom:g}, {cal.um_per_px:.2f} µm/px)" if cal.zoom and cal.um_per_px else ""
        lines = [f"{c.name}: {c.solve.error.rms_px:.3f} px RMS, max {c.solve.error.max_px:.2f} px, "
                 f"{len(c.solve.rejected)} points rejected" for c in cal.cameras]
        v = cal.validation
        if v is not None:
            lines.append(f"validation ({v.points} points, {v.method}): mean {v.mean_um:.2f} µm, "
                         f"max {v.max_um:.2f} µm{scale}" + (f"; {v.missed} missed" if v.missed else ""))
        self.text.setText("\n".join(lines))
        self.residuals = residuals_of(cal)
        for items, r in zip(self.residual_items, self.residuals):
            for key in ("inliers", "rejected"):
                idx, px = r[key]
                items[key].setData(idx.astype(float), np.maximum(px, 1e-3))  # log axis: no zero
        if v is not None:
            self.validation_item.setData(np.arange(len(v.errors_um), dtype=float), np.asarray(v.errors_um))
        else:
            self.validation_item.setData([], [])
        rejected = self.rejected()
        if rejected:
            self.rejected_text.setText(
                "Rejected (the matrices are solved without them): " + "; ".join(
                    f"{cal.cameras[k].name}: " + ", ".join(f"#{i} ({px:.1f} px)" for i, px in pts)
                    for k, pts in rejected.items())
                + ".\nAccept the calibration without them, or redo the run.")
        else:
            self.rejected_text.setText("No point was rejected.")
        self.accept_button.setEnabled(bool(rejected))
        self.redo_button.setEnabled(True)
        self.completeChanged.emit()

    def rejected(self) -> dict[int, list[tuple[int, float]]]:
        """camera index -> [(point index, residual px)] of the rejected points."""
        out = {}
        for k, r in enumerate(self.residuals):
            idx, px = r["rejected"]
            if len(idx):
                out[k] = [(int(i), float(p)) for i, p in zip(idx, px)]
        return out

    def accept_rejected(self) -> None:
        """The operator takes the calibration as solved without the rejected points: on to the tip and save."""
        if self.wiz.result[0] is None:
            return
        self.accepted = True
        self.completeChanged.emit()
        self.wiz.next()

    def isComplete(self) -> bool:  # noqa: N802
        return self.wiz.result[0] is not None and (self.accepted or not self.rejected())

    def validatePage(self) -> bool:  # noqa: N802 -- also for a programmatic next(): rejected points need a decision
        return self.isComplete()


class SavePage(QWizardPage):
    def __init__(self, wizard):
        super().__init__()
        self.wiz = wizard
        self.setTitle("Tip and save")
        lay = QVBoxLayout(self)
        self.text = QLabel("")
        self.text.setWordWrap(True)
        self.history = QListWidget()
        self.history.setMaximumHeight(220)
        lay.addWidget(self.text)
        lay.addWidget(QLabel("Calibrations of this manipulator in the store (Finish saves this one):"))
        lay.addWidget(self.history)
        self.folder = QLabel("")
        self.folder.setWordWrap(True)
        lay.addWidget(self.folder)
        lay.addStretch(1)

    def initializePage(self) -> None:  # noqa: N802
        cal = self.wiz.result[0]
        previous = self.wiz.store().latest(self.wiz.manipulator())
        lines = []
        if cal.marker_to_tip_um is not None:
            tip = np.asarray(cal.marker_to_tip_um)
            lines.append("marker-to-tip offset (measured at the grid's centre): "
                         + ", ".join(f"{x:.1f}" for x in tip) + f" µm in {cal.manipulator}'s frame")
            if previous is not None and previous.marker_to_tip_um is not None:
                d = float(np.linalg.norm(tip - previous.marker_to_tip_um))
                lines.append(f"  {d:.1f} µm from the previous calibration's ({previous.created:%Y-%m-%d %H:%M})"
                             + (": has the pattern or the jaw moved?" if d > 20.0 else ""))
        else:
            lines.append("marker-to-tip offset not measured: the rig profile's value ([gripper] marker_to_tip_um) "
                         "will be used, if it gives one")
        if cal.rotary_axis is not None:
            lines.append("rotary axis through " + ", ".join(f"{x:.0f}" for x in cal.rotary_axis.centre_um) + " µm")
        lines += [f"note: {n}" for n in cal.notes]
        self.text.setText("\n".join(lines))
        self.history.clear()
        for c in self.wiz.store().history(self.wiz.manipulator()):
            v = (c.document.get("validation") or {}).get("mean_um")
            self.history.addItem(f"{c.created:%Y-%m-%d %H:%M} zoom {c.zoom}"
                                 + (f", validation mean {v:.2f} µm" if v is not None else "") + f" ({c.path.name})")
        if not self.history.count():
            self.history.addItem("(none yet)")
        self.folder.setText(f"store: {self.wiz.store().folder}")
