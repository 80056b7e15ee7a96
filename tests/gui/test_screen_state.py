"""What the screen shows is the present (issue 18), widget by widget, without a rig: overlays belong to
the image they were computed on, the colours mean one thing each, the texts end with what they
describe, the banner says STOPPED / PAUSED / RIG BUSY."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest


def _overlay(key, n=50):
    from fibrobot_gui.overlays import ViewOverlay

    line = np.column_stack([np.linspace(100, 900, n), np.linspace(100, 600, n)])
    return ViewOverlay(key=key, skeletons=[(line, (60, 230, 110))], outlines=line.copy(), ends=line[[0, -1]],
                       notes=[(100.0, 100.0, "7: length")])


@pytest.fixture
def view(qtbot):
    from fibrobot_gui.overlays import ImageKey
    from fibrobot_gui.widgets.camera_view import CameraView

    v = CameraView(0, "camera 1")
    qtbot.addWidget(v)
    v.resize(600, 500)
    v.show()
    v.show_image(ImageKey("live", 0))
    v.set_frame(np.zeros((1028, 1226), np.uint8), (2056, 2452))
    return v


def _drawn(v) -> int:
    xs = v.outline_item.getData()[0]
    return v.overlay_counts()[0] + (0 if xs is None else len(xs)) + sum(t.isVisible() for t in v.notes)


def test_an_overlay_is_drawn_only_on_the_image_it_was_computed_on(view):
    from fibrobot_gui.overlays import ImageKey

    old, new = ImageKey("live", 0), ImageKey("live", 1)
    assert view.set_live(_overlay(old)) and _drawn(view) > 50
    view.set_grasp_points({"N": np.array([200.0, 200.0]), "S": np.array([800.0, 500.0])}, key=old)
    view.show_image(new)  # e.g. the zoom changed: what was computed on the old image goes at once
    assert _drawn(view) == 0 and view.overlay_counts()[1] == 0
    assert not view.set_live(_overlay(old))  # a late overlay of the old frames is dropped
    assert not view.set_grasp_points({"N": np.array([1.0, 1.0])}, key=old)
    assert _drawn(view) == 0 and view.overlay_counts()[1] == 0
    assert view.set_live(_overlay(new)) and _drawn(view) > 50
    view.show_image(ImageKey("offline", 2))  # live overlays never over an offline image
    assert _drawn(view) == 0


def test_the_scale_bar_follows_the_pixel_size_and_the_reset_button_the_frame(view, qtbot):
    view.set_pixel_size(2.244)  # 2X
    x2 = view.scale.getData()[0]
    label2 = view.scale_text.toPlainText()
    view.set_pixel_size(2.244 * 2 / 3)  # 3X: a µm is more pixels
    x3 = view.scale.getData()[0]
    um2, um3 = (float(t.split()[0]) for t in (label2, view.scale_text.toPlainText()))
    assert (x2[1] - x2[0]) * 2.244 == pytest.approx(um2, rel=1e-6)  # the bar is as long as it says
    assert (x3[1] - x3[0]) * 2.244 * 2 / 3 == pytest.approx(um3, rel=1e-6)
    assert um3 <= um2
    vb = view.plot.getViewBox()
    view.plot.setRange(xRange=(100, 300), yRange=(100, 300), padding=0)  # zoomed in by the operator
    view.reset_button.click()
    (x0, x1), (y0, y1) = vb.viewRange()
    assert x0 <= 0 and x1 >= 2452 - 1 and y0 <= 0 and y1 >= 2056 - 1


def test_a_proposals_points_are_labelled_once_and_a_forced_one_is_hollow(view):
    uv = {"N": np.array([300.0, 300.0]), "S": np.array([700.0, 700.0])}
    view.set_grasp_points(uv)  # the cycle's detection drew them
    view.show_proposal(uv, forced={"S"})

    def visible_labels(g):
        texts = [t for t in view._point_label_items.values() if t.isVisible() and t.toPlainText() == g]
        return len(texts) + (1 if g in view.targets else 0)
    assert visible_labels("N") == 1 and visible_labels("S") == 1  # not "NN" / "SS"
    assert view.targets["S"].brush.color().alpha() == 0 and view.targets["N"].brush.color().alpha() > 0
    view.clear_proposal()
    view.set_grasp_points(uv, hollow={"S"})  # the cycle's final points: the forced one stays hollow
    brushes = {(p["x"], p["y"]): p["brush"] for p in view.points.data}
    assert brushes[(700.0, 700.0)].color().alpha() == 0 and brushes[(300.0, 300.0)].color().alpha() > 0


def test_colours_mean_one_thing_each_and_a_found_fiber_is_not_called_graspable():
    from fibrobot_gui.overlays import object_class
    from fibrobot_gui.palette import CLASSES, GRIPPERS

    def obj(cls="fiber", grasp=None, border=False):
        return SimpleNamespace(id=1, object_class=cls, wet_grasp=grasp, touches_border=border, reason=None)
    assert object_class(obj()) == "fiber"  # a stereo rig's 2D analysis: found, not judged
    assert object_class(obj(grasp=SimpleNamespace(graspable=True))) == "graspable"
    assert object_class(obj(grasp=SimpleNamespace(graspable=False, failed_rule="length"))) == "set aside"
    assert object_class(obj("bond")) == "bond"
    assert object_class(obj("debris")) == "set aside"
    assert object_class(obj(border=True)) == "set aside"
    colours = [c for c, _ in CLASSES.values()] + list(GRIPPERS.values())
    for i, a in enumerate(colours):
        for b in colours[i + 1:]:
            assert np.linalg.norm(np.subtract(a, b)) > 60, (a, b)  # told apart at a glance


def test_a_borderline_fiber_is_drawn_in_its_own_colour_with_the_rule_beside_it():
    from fibrobot_gui.overlays import object_class, rejection_note

    def obj(graspable):
        grasp = SimpleNamespace(graspable=graspable, failed_rule=None if graspable else "borderline",
                                borderline=True, borderline_rule="straightness")
        return SimpleNamespace(id=7, object_class="fiber", wet_grasp=grasp, touches_border=False, reason=None)
    assert object_class(obj(False)) == "borderline"
    assert rejection_note(obj(False)) == "7: borderline (straightness)"
    # allowed (allow_borderline): graspable, still drawn as borderline, and no rejection note
    assert object_class(obj(True)) == "borderline"
    assert rejection_note(obj(True)) is None


def test_the_legend_names_every_colour_the_views_draw(qtbot):
    from fibrobot_gui.palette import CLASSES, GRIPPERS
    from fibrobot_gui.widgets.overlay_legend import OverlayLegend

    legend = OverlayLegend()
    qtbot.addWidget(legend)
    text = legend.text()
    for _rgb, words in CLASSES.values():
        assert words in text
    for g in GRIPPERS:
        assert f"{g}" in text
    assert "hollow" in text  # a forced point


def test_the_control_panel_says_paused_and_an_aborted_cycle_is_not_100_percent(qtbot):
    from fibrobot_gui.widgets.control_panel import ControlPanel

    c = ControlPanel("dry-fiber")
    qtbot.addWidget(c)
    c.set_ready(True)
    c.cycle_started()
    for k in range(4):
        c.on_step("approach", k, 14)
    c.pause_button.click()
    assert "PAUSED" in c.step_label.text()
    c.pause_button.click()
    assert "PAUSED" not in c.step_label.text() and "approach" in c.step_label.text()
    c.cycle_finished(SimpleNamespace(outcome="aborted", cause="Abort pressed", cycle_s=3.0, compute_s=0.5))
    assert c.progress.value() == 4 and "aborted" in c.progress.text().lower()
    c.cycle_started()
    c.on_step("acquire", 0, 14)
    c.cycle_finished(SimpleNamespace(outcome="success", cause=None, cycle_s=9.0, compute_s=1.0))
    assert c.progress.value() == c.progress.maximum()


def test_a_refused_zoom_message_goes_when_the_zoom_is_back(qtbot):
    from fibrobot_gui.widgets.control_panel import ControlPanel

    c = ControlPanel("dry-fiber")
    qtbot.addWidget(c)
    c.set_ready(True)
    c.cycle_started()
    c.cycle_refused("the optics are at zoom 3.00 but the calibrations are for zoom 2: set the zoom to 2 (Devices)")
    assert "REFUSED" in c.outcome.text()
    c.imaging_changed({"zoom": 3.0, "calibrated_zoom": 2.0})
    assert "REFUSED" in c.outcome.text()  # still true
    c.imaging_changed({"zoom": 2.0, "calibrated_zoom": 2.0})
    assert "REFUSED" not in c.outcome.text()


def test_the_banner_says_stopped_with_what_was_stopped_and_offers_resume(qtbot):
    from fibrobot_gui.widgets.status_banner import StatusBanner

    b = StatusBanner()
    qtbot.addWidget(b)
    b.show()
    assert not b.resume_button.isVisible()
    b.stopped("STOP ALL pressed", ["the auto-grasp cycle (step 5 of 14: approach)"], [])
    assert "STOPPED" in b.text() and "auto-grasp cycle" in b.text() and "Resume" in b.text()
    assert b.resume_button.isVisible() and b.resume_button.isEnabled()
    b.set_paused(True)
    assert "STOPPED" in b.text()  # the stop outranks a pause
    with qtbot.waitSignal(b.resume, timeout=1000):
        b.resume_button.click()
    b.resumed()
    assert "PAUSED" in b.text() and not b.resume_button.isVisible()
    b.set_paused(False)
    b.set_busy("opening the rig")
    assert "RIG BUSY" in b.text() and "opening the rig" in b.text()
    b.set_busy("")
    assert "STOPPED" not in b.text() and "BUSY" not in b.text() and "PAUSED" not in b.text()


def test_the_live_analysis_does_not_wipe_out_what_detect_found_graspable(view):
    from fibrobot_gui.overlays import ImageKey
    from fibrobot_gui.palette import rgb

    line = np.column_stack([np.linspace(100, 900, 40), np.linspace(100, 600, 40)])
    view.set_overlay([(line, rgb("graspable"))], {"N": line[5], "S": line[-5]})
    view.set_live(_overlay(ImageKey("live", 0)))  # the next live analysis: its fibers "found", not judged
    green = view._skeleton_layers["detect"][rgb("graspable")]
    live_z = max(i.zValue() for i in view._skeleton_layers["live"].values())
    assert len(green.getData()[0]) > 0 and green.zValue() > live_z  # drawn, over the live analysis
    view.show_image(ImageKey("live", 1))  # e.g. a new sample: Detect's find goes too
    assert green.getData()[0] is None or len(green.getData()[0]) == 0
