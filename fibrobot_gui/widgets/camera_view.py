"""A live camera view (pyqtgraph): the frame, and what the analysis saw drawn on it.

Overlays (each layer can be switched off, View menu): the segmentation
outlines, the skeletons coloured by class (:mod:`fibrobot_gui.palette`:
graspable fibers green, fibers found but not judged grey-blue, bonds cyan,
the rest red with the rule that set it aside), end and branch points, the
grasp points labelled N / S / W (a forced one hollow), the grippers' tips,
a scale bar in µm at the current pixel size, the epipolar line of the other
view's cursor, and the cursor's pixel, grey value and (with a calibration)
its position on the glass.

The view knows which image it shows (:meth:`CameraView.show_image`, an
:class:`~fibrobot_gui.overlays.ImageKey`): when that changes every overlay
computed on the old one goes, and an overlay of another image is not drawn.
The reset button (top right) frames the whole image again.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QLabel, QSizePolicy, QToolButton, QVBoxLayout, QWidget

from fibrobot_gui import palette
from fibrobot_gui.overlays import ImageKey

GRIPPER_COLOURS = palette.GRIPPERS
SCALE_BAR_LENGTHS_UM = (50, 100, 200, 250, 500, 1000, 2000)  # the bar: the longest within a sixth of the width


class CameraView(QWidget):
    cursor = Signal(int, float, float)  # camera index, u, v
    dragged = Signal(int, str, float, float)  # camera index, gripper, u, v: a grasp point dropped here
    clicked = Signal(int, float, float)  # camera index, u, v: a left click on the image while annotating

    def __init__(self, index: int, name: str, parent=None):
        super().__init__(parent)
        self.index, self.name = index, name
        self.um_per_px = None
        self.frames = None  # RigFrames, for the cursor's glass position
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.plot = pg.PlotWidget()
        self.plot.setAspectLocked(True)
        self.plot.invertY(True)
        self.plot.hideAxis("bottom")
        self.plot.hideAxis("left")
        self.plot.setTitle(name)
        self.image = pg.ImageItem(axisOrder="row-major")
        self.plot.addItem(self.image)
        self.skeletons: list[pg.PlotDataItem] = []  # one polyline item per colour and layer
        # the live analysis's skeletons, and Detect's and the cycles' targets drawn over them (a live
        # analysis does not wipe out which fibers Detect found graspable)
        self._skeleton_layers: dict[str, dict[tuple, pg.PlotDataItem]] = {"live": {}, "detect": {}}
        self._layer_points = {"live": 0, "detect": 0}
        self.points = pg.ScatterPlotItem(size=12, pen=pg.mkPen("w", width=1.5))
        self.plot.addItem(self.points)
        self.labels: list[pg.TextItem] = []
        self._point_label_items: dict[str, pg.TextItem] = {}
        self.scale = pg.PlotDataItem(pen=pg.mkPen(palette.SCALE_BAR, width=3))
        self.plot.addItem(self.scale)
        self.scale_text = pg.TextItem(color=palette.SCALE_BAR, anchor=(0.5, 1.2))
        self.plot.addItem(self.scale_text)
        self.tips = pg.ScatterPlotItem(size=14, symbol="+", pen=pg.mkPen("w", width=2))
        self.plot.addItem(self.tips)  # the grippers' jaw tips, from the calibration and the live positions
        self.tip_labels: list[pg.TextItem] = []
        self._tip_label_items: dict[str, pg.TextItem] = {}
        self._tip_pens: dict = {}
        self.epipolar = pg.PlotDataItem(pen=pg.mkPen(palette.EPIPOLAR, width=1, style=pg.QtCore.Qt.PenStyle.DashLine))
        self.plot.addItem(self.epipolar)  # the line the other view's cursor lies on
        self.outline_item = pg.PlotDataItem(pen=pg.mkPen(palette.OUTLINE, width=1), connect="finite")
        self.plot.addItem(self.outline_item)
        self.ends = pg.ScatterPlotItem(size=7, symbol="o", pen=pg.mkPen(palette.END_POINTS, width=1.5), brush=None)
        self.branches = pg.ScatterPlotItem(size=8, symbol="s", pen=pg.mkPen(palette.BRANCH_POINTS, width=1.5),
                                           brush=None)
        self.plot.addItem(self.ends)
        self.plot.addItem(self.branches)
        self.notes: list[pg.TextItem] = []  # reused: creating text items costs the UI thread
        self.layers = {"outlines": [self.outline_item], "end and branch points": [self.ends, self.branches],
                       "grasp points": [self.points], "gripper tips": [self.tips], "scale bar": [self.scale,
                       self.scale_text], "epipolar line": [self.epipolar]}
        self.hidden: set[str] = set()
        self.readout = QLabel(" ")  # fixed size: its text changes under the mouse, the layout must not
        self.readout.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        self.readout.setFixedHeight(self.readout.fontMetrics().lineSpacing() + 4)
        layout.addWidget(self.plot)
        layout.addWidget(self.readout)
        self.show_overlays = True
        self.targets: dict[str, pg.TargetItem] = {}  # the proposal's grasp points, draggable
        self.last_points: dict = {}
        self._hollow: set[str] = set()  # grasp points drawn hollow (forced by the operator)
        self._last = None
        self.image_key = ImageKey()  # what the view shows; overlays of anything else are not drawn
        self.reset_button = QToolButton(self.plot)  # over the plot's corner: no room taken from the image
        self.reset_button.setText("reset view")
        self.reset_button.setToolTip("frame the whole image again (after zooming or panning with the mouse)")
        self.reset_button.setStyleSheet("QToolButton { color: #ddd; background: rgba(60, 63, 70, 180); "
                                        "border: 1px solid #777; border-radius: 3px; padding: 1px 6px; }")
        self.reset_button.clicked.connect(self.reset_view)
        self.plot.scene().sigMouseMoved.connect(self._moved)
        self.annotating = False  # clicks on the image are the operator's annotations (``clicked``)
        self.annotation_marks = pg.ScatterPlotItem(size=13, symbol="x", pen=pg.mkPen(palette.ANNOTATION, width=2),
                                                   brush=pg.mkBrush(palette.ANNOTATION))
        self.annotation_pending = pg.ScatterPlotItem(size=13, symbol="o", pen=pg.mkPen(palette.ANNOTATION, width=2),
                                                     brush=None)
        self.plot.addItem(self.annotation_marks)
        self.plot.addItem(self.annotation_pending)
        self.plot.scene().sigMouseClicked.connect(self._clicked)

    def resizeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        super().resizeEvent(event)
        b = self.reset_button
        b.adjustSize()
        b.move(max(0, self.plot.width() - b.width() - 4), 4)

    # -- which image ------------------------------------------------------------
    def show_image(self, key: ImageKey) -> None:
        """The view now shows ``key``'s image: what was drawn of another goes."""
        if key != self.image_key:
            self.image_key = key
            self.clear_overlays()
            self.tips.setVisible(key.source == "live" and "gripper tips" not in self.hidden)
            for t in self.tip_labels:
                t.setVisible(key.source == "live" and "gripper tips" not in self.hidden)

    def _current(self, key: ImageKey | None) -> bool:
        return key is None or key == self.image_key

    def clear_overlays(self) -> None:
        """Every overlay of the analysis (skeletons, outlines, points, notes, grasp points) gone; the
        frame, the tips, the scale bar and a waiting proposal stay."""
        from fibrobot_gui.overlays import ViewOverlay

        self.set_live(ViewOverlay())
        self._set_skeletons([], "detect")
        self.set_grasp_points({})
        self._hollow = set()
        self.epipolar.setData([], [])

    def reset_view(self) -> None:
        """The whole frame in view again (the mouse's zoom and pan undone)."""
        h, w = getattr(self, "frame_shape", None) or (1, 1)
        self.plot.setRange(xRange=(0, w), yRange=(0, h), padding=0.02)

    def set_frame(self, image: np.ndarray, frame_shape: tuple[int, int] | None = None) -> None:
        """``image`` shown, reduced from a frame of ``frame_shape`` (h, w); coordinates stay the frame's."""
        first = self._last is None
        self._last = image
        shape = tuple(frame_shape) if frame_shape is not None else image.shape[:2]
        resized = shape != getattr(self, "frame_shape", None)
        self.frame_shape = shape
        self.image.setImage(image, autoLevels=False, levels=(0, 255 if image.dtype == np.uint8 else 65535))
        h, w = self.frame_shape
        self.image.setRect(0, 0, w, h)
        if first:
            self.plot.setRange(xRange=(0, w), yRange=(0, h), padding=0.02)
        if first or resized:
            self._draw_scale()

    def display_size_px(self) -> tuple[int, int]:
        """(w, h) in device pixels of the plot area the frame is drawn in."""
        r = self.plot.getViewBox().sceneBoundingRect()
        ratio = self.devicePixelRatioF()
        return max(1, int(r.width() * ratio)), max(1, int(r.height() * ratio))

    def set_pixel_size(self, um_per_px: float | None) -> None:
        """The pixel's footprint on the glass (µm) of the image shown now: the scale bar follows it (the
        zoom, or an offline image's own pixel size)."""
        self.um_per_px = um_per_px
        self._draw_scale()

    def _draw_scale(self) -> None:
        if self._last is None or not self.um_per_px:
            self.scale.setData([], [])
            self.scale_text.setText("")
            return
        h, w = self.frame_shape
        fits = [L for L in SCALE_BAR_LENGTHS_UM if L / self.um_per_px <= w / 6]
        length_um = float(fits[-1] if fits else SCALE_BAR_LENGTHS_UM[0])
        px = length_um / self.um_per_px
        x0, y0 = w - px - 0.03 * w, h - 0.03 * h
        self.scale.setData([x0, x0 + px], [y0, y0])
        self.scale_text.setText(f"{length_um:.0f} µm")
        self.scale_text.setPos(x0 + px / 2, y0)

    def set_overlay(self, skeletons: list[tuple[np.ndarray, tuple]], grasp_points: dict[str, np.ndarray],
                    key: ImageKey | None = None) -> bool:
        """``skeletons``: (points (N, 2) u, v; colour); ``grasp_points``: gripper -> (u, v); ``key``: the
        image they were computed on (not drawn on another: returns False)."""
        if not self._current(key):
            return False
        self._set_skeletons(skeletons, "detect")
        self.set_grasp_points(grasp_points if self.show_overlays else {})
        return True

    def _set_skeletons(self, skeletons, layer: str = "live") -> None:
        items = self._skeleton_layers[layer]
        points = 0
        by_colour: dict[tuple, list[np.ndarray]] = {}
        for pts, colour in (skeletons if self.show_overlays else []):
            by_colour.setdefault(tuple(colour), []).append(np.asarray(pts, dtype=float))
        for colour in set(items) - set(by_colour):
            items[colour].setData([], [])
        for colour, lines in by_colour.items():  # polylines, NaN between objects: one item per colour, reused
            xy = np.vstack([np.vstack([ln, [np.nan, np.nan]]) for ln in lines])
            item = items.get(colour)
            if item is None:
                item = pg.PlotDataItem(pen=pg.mkPen(colour, width=2.5 if layer == "detect" else 2), connect="finite")
                item.setZValue(2 if layer == "detect" else 1)
                self.plot.addItem(item)
                items[colour] = item
            item.setData(xy[:, 0], xy[:, 1])
            item.setVisible("skeletons" not in self.hidden)
            points += int(np.isfinite(xy[:, 0]).sum())
        self._layer_points[layer] = points
        self._skeleton_points = sum(self._layer_points.values())
        self.skeletons = [item for layer_items in self._skeleton_layers.values() for item in layer_items.values()]

    def set_grasp_points(self, grasp_points: dict[str, np.ndarray], key: ImageKey | None = None,
                         hollow: set[str] | None = None) -> bool:
        """Only the grasp points (the skeletons drawn stay); ``hollow``: those the operator forced.
        While a proposal's draggable points are shown, its grippers' points are not drawn twice."""
        if not self._current(key):
            return False
        self.last_points = dict(grasp_points)
        if hollow is not None:
            self._hollow = set(hollow)
        shown = {g: uv for g, uv in grasp_points.items() if g not in self.targets}
        self.labels = self._place_labels(self._point_label_items, shown, "{g}", (-0.3, 1.0), 0.0, "grasp points")
        self.points.setData([{"pos": (float(uv[0]), float(uv[1])),
                              "brush": pg.mkBrush(0, 0, 0, 0) if g in self._hollow
                              else pg.mkBrush(*GRIPPER_COLOURS.get(g, (255, 255, 255))),
                              "pen": pg.mkPen(GRIPPER_COLOURS.get(g, (255, 255, 255)), width=2.5)
                              if g in self._hollow else pg.mkPen("w", width=1.5)}
                             for g, uv in shown.items()])
        return True

    def _place_labels(self, items: dict, points: dict, text: str, anchor, offset_px: float, layer: str) -> list:
        """One text item per gripper, made once and then moved (making text items costs the UI thread);
        those of grippers not in ``points`` hidden.  Returns the items shown."""
        for g, uv in points.items():
            label = items.get(g)
            if label is None:
                label = pg.TextItem(text.format(g=g), color=GRIPPER_COLOURS.get(g, (255, 255, 255)), anchor=anchor)
                self.plot.addItem(label)
                items[g] = label
            label.setPos(float(uv[0]) + offset_px, float(uv[1]) + offset_px)
            label.setVisible(layer not in self.hidden)
        for g, label in items.items():
            if g not in points:
                label.setVisible(False)
        return [items[g] for g in points]

    def set_hollow(self, grippers: set[str]) -> None:
        """These grippers' grasp points drawn hollow (the operator forced them)."""
        self.set_grasp_points(self.last_points, hollow=set(grippers))

    def set_live(self, ov) -> bool:
        """A live analysis's overlay (a :class:`fibrobot_gui.overlays.ViewOverlay`); the grasp points stay.
        Not drawn (returns False) if it was computed on another image than the one shown."""
        if not self._current(ov.key):
            return False
        self._set_skeletons(ov.skeletons)
        if len(ov.outlines):
            self.outline_item.setData(ov.outlines[:, 0], ov.outlines[:, 1])
        else:
            self.outline_item.setData([], [])
        for item, pts in ((self.ends, ov.ends), (self.branches, ov.branches)):
            if len(pts):
                item.setData(pos=pts)
            else:
                item.setData([], [])
        while len(self.notes) < len(ov.notes):
            t = pg.TextItem(color=palette.RULE_NOTE, anchor=(0.0, 1.0))
            self.plot.addItem(t)
            self.notes.append(t)
        show = "rules" not in self.hidden
        for k, t in enumerate(self.notes):
            if k < len(ov.notes):
                u, v, text = ov.notes[k]
                t.setText(text)
                t.setPos(u, v)
            t.setVisible(show and k < len(ov.notes))
        self._apply_layers()
        return True

    def set_layer(self, name: str, on: bool) -> None:
        (self.hidden.discard if on else self.hidden.add)(name)
        self._apply_layers()

    def _apply_layers(self) -> None:
        for name, items in self.layers.items():
            for item in items:
                item.setVisible(name not in self.hidden)
        for item in self.skeletons:
            item.setVisible("skeletons" not in self.hidden)
        if "rules" in self.hidden:
            for t in self.notes:
                t.setVisible(False)
        for t in self.labels:
            t.setVisible("grasp points" not in self.hidden)
        live = self.image_key.source == "live"  # live positions: not over an offline image
        self.tips.setVisible(live and "gripper tips" not in self.hidden)
        for t in self.tip_labels:
            t.setVisible(live and "gripper tips" not in self.hidden)

    def show_tips(self, tips_uv: dict[str, np.ndarray]) -> None:
        """The jaw tips (5 Hz while axes move): markers moved, labels made once per gripper and moved."""
        self.tip_labels = self._place_labels(self._tip_label_items, tips_uv, "{g} tip", (0.0, 0.0), 8.0,
                                             "gripper tips")
        if self.image_key.source != "live":
            for t in self.tip_labels:
                t.setVisible(False)
        if not tips_uv:
            self.tips.setData([], [])
            return
        pens = self._tip_pens
        for g in tips_uv:
            if g not in pens:  # made once: pens and per-point dictionaries cost the UI thread at 5 Hz
                pens[g] = pg.mkPen(GRIPPER_COLOURS.get(g, (255, 255, 255)), width=2)
        self.tips.setData(pos=np.array([[float(uv[0]), float(uv[1])] for uv in tips_uv.values()]),
                          pen=[pens[g] for g in tips_uv])

    def show_epipolar_line(self, line_abc) -> None:
        """The epipolar line a*u + b*v + c = 0 of the other view's cursor (None: hide)."""
        if line_abc is None or self._last is None:
            self.epipolar.setData([], [])
            return
        a, b, c = line_abc
        h, w = self.frame_shape
        if abs(b) > abs(a):
            u = np.array([0.0, w])
            v = -(a * u + c) / b
        else:
            v = np.array([0.0, h])
            u = -(b * v + c) / a
        self.epipolar.setData(u, v)

    def show_proposal(self, points_uv: dict[str, np.ndarray], forced: set[str] = frozenset()) -> None:
        """Draggable grasp points (supervised mode); a forced one is drawn hollow."""
        for g, uv in points_uv.items():
            colour = GRIPPER_COLOURS.get(g, (255, 255, 255))
            t = self.targets.get(g)
            if t is None:
                t = pg.TargetItem(pos=(float(uv[0]), float(uv[1])), size=18, symbol="o", movable=True,
                                  pen=pg.mkPen(colour, width=2), brush=pg.mkBrush(*colour, 120),
                                  label=g, labelOpts={"color": colour, "offset": (12, -12)})
                t.sigPositionChangeFinished.connect(lambda item, g=g: self._drop(g, item))
                self.plot.addItem(t)
                self.targets[g] = t
            else:
                t.blockSignals(True)
                t.setPos(float(uv[0]), float(uv[1]))
                t.blockSignals(False)
            t.setBrush(pg.mkBrush(0, 0, 0, 0) if g in forced else pg.mkBrush(*colour, 120))
        self.set_grasp_points(self.last_points)  # the proposal's grippers: drawn once, by their draggable points

    def clear_proposal(self) -> None:
        for t in self.targets.values():
            self.plot.removeItem(t)
        self.targets = {}
        self.set_grasp_points(self.last_points)

    def _drop(self, gripper: str, item) -> None:
        p = item.pos()
        self.dragged.emit(self.index, gripper, float(p.x()), float(p.y()))

    def overlay_counts(self) -> tuple[int, int]:
        """(skeleton points drawn, grasp points drawn)."""
        return getattr(self, "_skeleton_points", 0), len(self.points.data)

    def _clicked(self, event) -> None:
        if not self.annotating or event.button() != Qt.MouseButton.LeftButton or self._last is None:
            return
        p = self.plot.getViewBox().mapSceneToView(event.scenePos())
        h, w = self.frame_shape
        if 0 <= p.x() < w and 0 <= p.y() < h:
            event.accept()
            self.clicked.emit(self.index, float(p.x()), float(p.y()))

    def set_annotations(self, done_uv, pending_uv) -> None:
        """The operator's marked points on this view's image (n, 2), and those of the object being marked."""
        for item, pts in ((self.annotation_marks, done_uv), (self.annotation_pending, pending_uv)):
            a = np.asarray(pts, dtype=float).reshape(-1, 2)
            item.setData(a[:, 0], a[:, 1])

    def _moved(self, pos) -> None:
        if self._last is None:
            return
        p = self.plot.getViewBox().mapSceneToView(pos)
        u, v = p.x(), p.y()
        h, w = self.frame_shape
        if 0 <= u < w and 0 <= v < h:
            sy, sx = self._last.shape[0] / h, self._last.shape[1] / w
            grey = int(self._last[min(int(v * sy), self._last.shape[0] - 1), min(int(u * sx), self._last.shape[1] - 1)])
            text = f"{self.name}: u {u:.0f}, v {v:.0f}, grey {grey}"
            if self.frames is not None:
                xyz = self.frames.backproject("N", [u, v], 0.0, camera=self.index)[0]
                text += f"; on the glass x {xyz[0]:.0f}, y {xyz[1]:.0f} µm (N's frame)"
            self.readout.setText(text)
            self.cursor.emit(self.index, u, v)
