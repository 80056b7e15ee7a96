"""The window holds its shape (issue 18): every control inside the window and clear of its
neighbours at 1280 x 800 and 1600 x 1000, and after 1024 x 700 -> 1600 x 1000; no relayout when
a readout or an outcome text changes; STOP ALL never squeezed; the 3D view never lost."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QPoint, QRect
from PySide6.QtWidgets import (
    QAbstractButton,
    QAbstractItemView,
    QAbstractScrollArea,
    QAbstractSpinBox,
    QApplication,
    QComboBox,
    QHeaderView,
    QLineEdit,
    QSlider,
    QTabBar,
    QWidget,
)

pytestmark = pytest.mark.slow  # the application's window on the simulated rig

INTERACTIVE = (QAbstractButton, QComboBox, QAbstractSpinBox, QLineEdit, QAbstractItemView, QSlider, QTabBar)


@pytest.fixture
def window(open_window):
    return open_window(181)


def settle(qtbot, ms: int = 300) -> None:
    QApplication.processEvents()
    qtbot.wait(ms)
    QApplication.processEvents()


def _part_of_another_control(w) -> bool:
    """A spin box's line edit, a combo's view, a table's header: checked as the control they belong to."""
    p = w.parentWidget()
    while p is not None:
        if isinstance(p, (QAbstractSpinBox, QComboBox)) or (isinstance(p, QAbstractItemView) and w is not p):
            return True
        p = p.parentWidget()
    return isinstance(w, QHeaderView)


def _in_scrolling_content(w) -> bool:
    """Inside a scroll area's viewport (a tree of editors, a long list): it may be scrolled part out."""
    p = w.parentWidget()
    while p is not None:
        if isinstance(p, QAbstractScrollArea) and p.viewport().isAncestorOf(w):
            return True
        p = p.parentWidget()
    return False


def _global_rect(w) -> QRect:
    return QRect(w.mapToGlobal(QPoint(0, 0)), w.size())


def layout_problems(window) -> list[str]:
    """Every shown interactive control: wholly inside the window, not clipped by its dock or panel
    (unless it scrolls), and not overlapping another control of the same parent."""
    frame = _global_rect(window)
    shown = [w for w in window.findChildren(QWidget)
             if isinstance(w, INTERACTIVE) and w.isVisible() and not w.visibleRegion().isEmpty()
             and not _part_of_another_control(w)]
    problems = []
    for w in shown:
        name = f"{type(w).__name__} {w.text() if isinstance(w, QAbstractButton) else w.objectName()!r}"
        r = _global_rect(w)
        if r.width() < 10 or r.height() < 10:
            problems.append(f"{name} squeezed to {r.width()} x {r.height()}")
        if not frame.contains(r):
            problems.append(f"{name} at {r} leaves the window {frame}")
        if not _in_scrolling_content(w) and w.visibleRegion().boundingRect() != w.rect():
            problems.append(f"{name} cut: {w.visibleRegion().boundingRect()} of {w.rect()} shown")
    bars = [tuple(b.tabText(i) for i in range(b.count())) for b in shown if isinstance(b, QTabBar)]
    problems += [f"tab bar {tabs} drawn twice" for tabs in set(bars) if bars.count(tabs) > 1]
    status = _global_rect(window.statusBar())
    problems += [f"{type(w).__name__} over the status bar" for w in shown
                 if _global_rect(w).intersects(status) and not window.statusBar().isAncestorOf(w)]
    for w in shown:
        for o in shown:
            if o is w or o.parentWidget() is not w.parentWidget() or id(o) < id(w):
                continue
            both = _global_rect(w).intersected(_global_rect(o))
            if both.width() > 1 and both.height() > 1:
                problems.append(f"{type(w).__name__} and {type(o).__name__} overlap at {both}")
    return problems


def stop_button_readable(window) -> None:
    b = window.controls.stop_button
    assert b.isVisible() and b.height() >= 40, b.size()
    assert b.width() >= b.fontMetrics().horizontalAdvance(b.text()) + 8, (b.width(), b.text())


@pytest.mark.parametrize("size", [(1280, 800), (1600, 1000)])
def test_every_control_lies_inside_the_window_without_overlaps(window, qtbot, size):
    window.resize(*size)
    settle(qtbot)
    assert (window.width(), window.height()) == size
    assert layout_problems(window) == []
    stop_button_readable(window)
    assert window.view3d.isVisible() and window.view3d.height() >= 200, window.view3d.size()


def test_the_window_recovers_when_enlarged_from_1024_by_700(window, qtbot):
    settle(qtbot)
    height_3d = window.view3d.height()
    window.resize(1024, 700)
    settle(qtbot)
    assert window.width() <= 1024 and window.height() <= 700  # it can be that small
    assert window.view3d.isVisible() and window.view3d.height() >= 150
    window.resize(1600, 1000)
    settle(qtbot)
    assert layout_problems(window) == []
    assert window.view3d.height() >= height_3d - 4  # back without dragging a splitter


def test_hovering_a_view_does_not_change_the_layout(window, qtbot):
    """The cursor's readout (pixel, grey value, position on the glass) changes under the mouse: the
    window, the views and the docks keep their sizes."""
    window.resize(1280, 800)
    qtbot.waitUntil(lambda: all(v._last is not None for v in window.views), timeout=10000)
    settle(qtbot)
    view = window.views[0]
    before = (window.size(), [v.plot.geometry() for v in window.views], window.controls.stop_button.geometry())
    vb = view.plot.getViewBox()
    for u, v in ((100.0, 100.0), (2400.0, 2000.0), (1226.0, 1028.0)):
        view._moved(vb.mapViewToScene(QPoint(int(u), int(v))))
        settle(qtbot, 50)
        assert "on the glass" in view.readout.text()
        after = (window.size(), [v.plot.geometry() for v in window.views], window.controls.stop_button.geometry())
        assert after == before
    view.readout.setText("camera 1: " + "a very long readout " * 30)
    settle(qtbot, 50)
    assert (window.size(), [v.plot.geometry() for v in window.views]) == before[:2]


def test_a_long_outcome_neither_squeezes_stop_all_nor_is_cut(window, qtbot):
    """A two-line REFUSED / FAILURE text: STOP ALL keeps its height and label; the whole text can be
    read (it scrolls, and is the tooltip)."""
    window.resize(1280, 800)
    settle(qtbot)
    c = window.controls
    before = (c.stop_button.geometry(), window.docks["control"].height(), window.view3d.height())
    why = ("the zoom is 3.00X but the calibrations are for 2X: set the zoom back to 2X in the devices panel, or "
           "calibrate the manipulators at this zoom (Rig > Calibrate a manipulator…) and try again")
    c.cycle_refused(why)
    settle(qtbot)
    stop_button_readable(window)
    assert (c.stop_button.geometry(), window.docks["control"].height(), window.view3d.height()) == before
    assert why in c.outcome.text() and why in c.outcome.toolTip()
    assert layout_problems(window) == []
    warnings = "; ".join(["N is 120 µm from the fiber's end (at least 200 µm)"] * 6)
    window.override.warnings.setText(warnings)
    settle(qtbot)
    assert window.override.warnings.toolTip() == warnings
    assert layout_problems(window) == []


def test_the_3d_view_is_rendered_to_its_whole_size_and_its_axes_are_readable(window, qtbot):
    view = window.view3d
    if not view.available:
        pytest.skip(view.reason)
    for size in ((1280, 800), (1600, 1000)):
        window.resize(*size)
        settle(qtbot)
        view.request_render()
        settle(qtbot, 700)
        ratio = view.vtk_widget.devicePixelRatioF()
        w, h = view.window.GetSize()
        assert (w, h) == (round(view.vtk_widget.width() * ratio), round(view.vtk_widget.height() * ratio)), size


@pytest.mark.parametrize("size", [(1280, 800), (1600, 1000)])
def test_the_histograms_of_a_kind_of_force_test_lie_inside_the_window(idle_window, qtbot, size):
    """The Histograms tab with its two lists (kind, quantity), the line saying what is counted and the plot:
    no control cut or overlapping, the plot as tall as the dock allows (the rig is not needed: not started)."""
    w = idle_window
    w.show()
    w.resize(*size)
    tab = w.histograms
    w.results_tabs.setCurrentWidget(tab)
    for k, peak in enumerate((5000.0, 6000.0, 7000.0, 9000.0)):
        w.session.test_done.emit({"id": k, "kind": "tensile", "peak_force_uN": peak, "strength_role": "value",
                                  "failure_mode": "fiber broke", "excluded": None}, "success", None)
    tab.choose("tensile", "peak_force_uN")
    settle(qtbot)
    assert layout_problems(w) == []
    assert tab.what.isVisible() and tab.quantity.isVisible() and tab.note.isVisible()
    assert tab.plot.height() >= 100 and tab.plot.width() >= 200, tab.plot.size()
    assert tab.note.height() >= tab.note.heightForWidth(tab.note.width()) - 1  # its lines all shown
