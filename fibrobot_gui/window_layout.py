"""The main window's docks and their default layout, made to hold its shape.

The side columns (devices and parameters on the left; control, supervised and the 3D view on the
right) run the window's full height; the results, histograms and log sit under the camera views
only.  The control and supervised panels keep their own height (never more: extra room goes to
the 3D view, so it comes back when the window is enlarged); the 3D view has a floor it is never
squeezed below, and the camera views give way first.  Usable down to 1280 x 800.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDockWidget, QHBoxLayout, QMainWindow, QSizePolicy, QTabWidget, QVBoxLayout, QWidget

DEFAULT_SIZE = (1600, 1000)
SIDE_WIDTH = (370, 340)  # the left (devices) and right (control) columns' default widths
VIEW3D_MIN_HEIGHT = 160  # the 3D view and its preset buttons, at the smallest window (1024 x 700)
BOTTOM_HEIGHT = 270  # the results and log strip's default height (the views' images are width-bound)
LAYOUT_VERSION = 2  # a layout remembered by an older version (other docks, other corners) is not restored

Area = Qt.DockWidgetArea


def dock(window: QMainWindow, title: str, widget: QWidget, area,
         orientation=Qt.Orientation.Vertical) -> QDockWidget:
    d = QDockWidget(title, window)
    d.setObjectName(title)  # the layout is remembered by name
    d.setWidget(widget)
    window.addDockWidget(area, d, orientation)
    return d


def keep_own_height(widget: QWidget) -> None:
    """The widget is as tall as it needs and no taller: a dock column's extra room goes elsewhere;
    narrow margins (the right column fits 1024 x 700)."""
    policy = widget.sizePolicy()
    policy.setVerticalPolicy(QSizePolicy.Policy.Maximum)
    widget.setSizePolicy(policy)
    widget.layout().setContentsMargins(6, 4, 6, 4)
    widget.layout().setVerticalSpacing(4)


def build(window) -> None:
    """The window's centre (the camera views) and its docks, laid out as by default."""
    from fibrobot_gui.widgets.camera_view import CameraView
    from fibrobot_gui.widgets.overlay_legend import OverlayLegend
    from fibrobot_gui.widgets.status_banner import StatusBanner

    centre = QWidget()
    column = QVBoxLayout(centre)  # the banner over the views, the colours' legend under them
    column.setContentsMargins(2, 2, 2, 2)
    window.banner = StatusBanner()
    window.legend = OverlayLegend()
    row = QHBoxLayout()
    n_views = 1 if window.session.mode == "wet" else 2
    window.views = [CameraView(k, f"camera {k + 1}" if n_views > 1 else "top camera") for k in range(n_views)]
    for v in window.views:
        row.addWidget(v)
    column.addWidget(window.banner)
    column.addLayout(row, 1)
    column.addWidget(window.legend)
    centre.setMinimumSize(200, 150)  # the views give way first, but stay in sight
    window.setCentralWidget(centre)
    # the side columns the window's full height, the bottom strip under the views only
    window.setCorner(Qt.Corner.TopLeftCorner, Area.LeftDockWidgetArea)
    window.setCorner(Qt.Corner.BottomLeftCorner, Area.LeftDockWidgetArea)
    window.setCorner(Qt.Corner.TopRightCorner, Area.RightDockWidgetArea)
    window.setCorner(Qt.Corner.BottomRightCorner, Area.RightDockWidgetArea)
    window.setDockOptions(QMainWindow.DockOption.AnimatedDocks | QMainWindow.DockOption.AllowTabbedDocks)

    keep_own_height(window.controls)
    # the step label says what the start or the cycle does: any length, never widening the column
    window.controls.step_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
    keep_own_height(window.override)
    window.view3d.setMinimumHeight(VIEW3D_MIN_HEIGHT)
    window.view3d.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
    d = window.docks = {}
    d["control"] = dock(window, "Control", window.controls, Area.RightDockWidgetArea)
    d["supervised"] = dock(window, "Supervised", window.override, Area.RightDockWidgetArea)
    d["3d"] = dock(window, "3D", window.view3d, Area.RightDockWidgetArea)
    d["devices"] = dock(window, "Devices", window.devices, Area.LeftDockWidgetArea)
    d["parameters"] = dock(window, "Parameters", window.parameters, Area.LeftDockWidgetArea)
    window.tabifyDockWidget(d["devices"], d["parameters"])
    d["devices"].raise_()
    # the table and its histograms as tabs inside one dock (a second group of tabbed docks gets a
    # stray copy of its tab bar drawn over the status bar in Qt 6.12)
    results = QTabWidget()
    results.setDocumentMode(True)
    results.addTab(window.results_panel, "Table")
    results.addTab(window.histograms, "Histograms")  # the fibers', or a kind of force test's quantity
    results.addTab(window.skipped, "Skipped")  # the targets a session skips on this sample, and Clear
    results.addTab(window.force_tests, "Tests")  # force tests: the protocol, the live curve, the tests done
    window.results_tabs = results
    side_by_side = Qt.Orientation.Horizontal
    d["results"] = dock(window, "Results", results, Area.BottomDockWidgetArea, side_by_side)
    d["log"] = dock(window, "Log", window.log_panel, Area.BottomDockWidgetArea, side_by_side)
    d["results"].raise_()
    default_sizes(window)


def default_sizes(window) -> None:
    d = window.docks
    window.resizeDocks([d["devices"], d["control"]], list(SIDE_WIDTH), Qt.Orientation.Horizontal)
    window.resizeDocks([d["results"]], [BOTTOM_HEIGHT], Qt.Orientation.Vertical)
    window.resizeDocks([d["results"], d["log"]], [1, 1], Qt.Orientation.Horizontal)
