"""The annotation tool: an operator's own grasp points clicked on an offline image (real mouse clicks on the
view), saved as the ``fibrobot evaluate`` CSV and read back by ``evaluate``, which must find every marked
fiber and bond where it was clicked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPointF, Qt
from PySide6.QtTest import QTest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.cli import main
from fibrobot_core.vision.frames import read_image
from tests.conftest import SAMPLE_IMAGE

UM = 4.49


@pytest.fixture
def window(open_window):
    return open_window(31)


def _click(qtbot, view, u: float, v: float) -> None:
    """A left click where image pixel (u, v) is drawn in ``view``."""
    scene = view.plot.getViewBox().mapViewToScene(QPointF(u, v))
    at = view.plot.mapFromScene(scene)
    QTest.mouseClick(view.plot.viewport(), Qt.MouseButton.LeftButton, pos=at)
    qtbot.wait(20)


def test_clicked_grasp_points_round_trip_through_evaluate(window, qtbot, catch, tmp_path):
    assert window.annotate() is None  # the live cameras: nothing to annotate, said
    assert "open them first" in window.log.toPlainText()
    with catch(window.session.offline, 30000):
        window.open_images([SAMPLE_IMAGE], um_per_px=UM)
    dialog = window.annotate()
    view = window.views[0]
    view.plot.setRange(xRange=(0, view.frame_shape[1]), yRange=(0, view.frame_shape[0]), padding=0)
    qtbot.wait(100)
    truth = analyze_image(read_image(SAMPLE_IMAGE), um_per_px=UM)  # the algorithm's own choices, to click
    fibers = [o for o in truth.objects if o.object_class == "fiber" and o.wet_grasp.graspable]
    assert len(fibers) >= 5
    for o in fibers:
        for u, v in o.wet_grasp.grasp_points_px:
            _click(qtbot, view, u, v)
    assert len(dialog.model.rows) == len(fibers)
    done, pending = view.annotation_marks.getData(), view.annotation_pending.getData()
    assert len(done[0]) == 2 * len(fibers) and (pending[0] is None or len(pending[0]) == 0)
    # a stray click, taken back
    _click(qtbot, view, 20.0, 20.0)
    assert len(dialog.model.pending) == 1 and len(view.annotation_pending.getData()[0]) == 1
    dialog.undo_button.click()
    assert dialog.model.pending == []
    # a bond: three clicks on its pixels (N, S on one fiber, W on the other)
    bond = next(o for o in truth.objects if o.object_class == "bond")
    dialog.kind.setCurrentIndex(dialog.kind.findData("bond"))
    rows, cols = np.nonzero(bond.mask)
    on_bond = np.column_stack([cols + bond.bbox_px[0], rows + bond.bbox_px[1]])
    for target in np.asarray(bond.end_points_px[:3], dtype=float):
        u, v = on_bond[int(np.argmin(np.linalg.norm(on_bond - target, axis=1)))]
        _click(qtbot, view, float(u), float(v))
    assert [r[1] for r in dialog.model.rows].count("bond") == 1
    saved = dialog.save(tmp_path / "operator.csv")
    assert saved is not None and saved.read_text().splitlines()[0] == "image,u1,v1,u2,v2,u3,v3"

    out = tmp_path / "evaluation.json"
    assert main(["evaluate", str(SAMPLE_IMAGE), "--truth", str(saved), "--um-per-px", str(UM),
                 "--json", str(out)]) == 0
    total = json.loads(out.read_text())["total"]
    assert total["tp"] == len(fibers) and total["fn"] == 0 and total["fp"] == 0  # every click on its fiber
    assert total["mean_grasp_point_distance_um"] < 3 * UM  # where the algorithm put them, to a click's precision
    assert total["bonds"]["marked"] == 1 and total["bonds"]["found_as_bond"] == 1


def test_a_click_without_the_tool_open_marks_nothing_and_live_view_clears_the_marks(window, qtbot, catch):
    with catch(window.session.offline, 30000):
        window.open_images([SAMPLE_IMAGE], um_per_px=UM)
    view = window.views[0]
    _click(qtbot, view, 400.0, 400.0)
    assert window.annotation is None
    dialog = window.annotate()
    _click(qtbot, view, 400.0, 400.0)
    _click(qtbot, view, 600.0, 400.0)
    assert len(dialog.model.rows) == 1 and dialog.model.rows[0][0] == Path(SAMPLE_IMAGE).name
    assert len(view.annotation_marks.getData()[0]) == 2
    window.live_action.setChecked(True)  # back to the cameras: the marks are of the image, not of them
    qtbot.wait(50)
    x = view.annotation_marks.getData()[0]
    assert x is None or len(x) == 0
    assert len(dialog.model.rows) == 1  # kept, to be saved
