"""What the window shows is the present (issue 18), on the simulated rig: overlays vanish with the image
they were computed on, texts end with what they describe, the 3D view shows the proposal as proposed,
the banner says STOPPED / PAUSED, and the override rules see the grippers' order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # the application's window on the simulated rig

SAMPLE = Path(__file__).resolve().parents[2] / "resources" / "sample_fibers.png"


@pytest.fixture
def window(open_window):
    return open_window(301)


def _live_drawn(window) -> int:
    from fibrobot_gui.main_window import overlay_total

    return overlay_total(window) + sum(len(v.outline_item.xData if v.outline_item.xData is not None else [])
                                       for v in window.views)


def test_live_overlays_go_with_the_live_analysis_and_a_late_one_is_not_drawn(window, qtbot, catch):
    with catch(window.session.live_objects, 30000):
        window.controls.live_box.setChecked(True)
    qtbot.waitUntil(lambda: _live_drawn(window) > 100, timeout=10000)
    window.controls.live_box.setChecked(False)
    assert _live_drawn(window) == 0  # at once
    qtbot.wait(1500)  # an analysis still in flight then does not come back
    assert _live_drawn(window) == 0


def test_offline_images_and_back_live_each_show_only_their_own_overlays_and_zoom(window, qtbot, catch):
    with catch(window.session.detection, 30000):
        window.controls.detect_button.click()
    view = window.views[0]
    assert view.overlay_counts()[1] == 2  # Detect's N and S on the live frames
    with catch(window.session.offline, 30000):
        window.open_images([SAMPLE], um_per_px=4.49)
    assert view.overlay_counts()[1] == 0  # the live grasp points are not on the offline image
    assert not view.tips.isVisible()  # nor the grippers' live tips
    assert view.overlay_counts()[0] > 100  # the offline image's own analysis is
    assert view.scale_text.toPlainText()  # a scale bar at the image's own 4.49 µm/px
    um = float(view.scale_text.toPlainText().split()[0])
    x = view.scale.getData()[0]
    assert (x[1] - x[0]) * 4.49 == pytest.approx(um, rel=1e-6)
    view.plot.setRange(xRange=(10, 60), yRange=(10, 60), padding=0)  # the operator zooms in on it
    window.live_action.setChecked(True)  # back to the cameras
    assert view.overlay_counts() == (0, 0) and len(view.outline_item.xData or []) == 0
    (x0, x1), _ = view.plot.getViewBox().viewRange()
    assert x1 - x0 > 1000  # the offline zoom and pan are gone
    qtbot.waitUntil(lambda: view.frame_shape == (2056, 2452), timeout=5000)
    qtbot.wait(1000)  # later frames and cycles: nothing of the offline image comes back
    assert view.overlay_counts()[0] == 0


def test_a_zoom_change_clears_the_overlays_rescales_the_bar_and_ends_the_refusal(window, qtbot, catch):
    session, view = window.session, window.views[0]
    with catch(session.live_objects, 30000):
        window.controls.live_box.setChecked(True)
    qtbot.waitUntil(lambda: _live_drawn(window) > 100, timeout=10000)
    px_2x, epoch = view.um_per_px, session.view_epoch
    from PySide6.QtCore import QObject, Slot

    class Probe(QObject):  # connected after the window: sees the views as the zoom's news left them
        seen: list = []

        @Slot(dict)
        def imaging(self, state):
            self.seen.append((state.get("zoom"), _live_drawn(window)))
    probe = Probe()
    session.imaging.connect(probe.imaging)
    with catch(session.imaging, 30000):
        session.set_imaging(zoom=3.0)
    zoom, drawn = probe.seen[-1]
    assert zoom == pytest.approx(3.0, abs=0.01) and drawn == 0  # the 2X overlays went with the 2X image
    assert session.view_epoch > epoch and all(v.image_key.epoch == session.view_epoch for v in window.views)
    assert view.um_per_px == pytest.approx(px_2x * 2.0 / 3.0, rel=0.01)  # the bar at the 3X pixel size
    qtbot.waitUntil(lambda: _live_drawn(window) > 100, timeout=10000)  # the 3X frames' own analysis
    window.controls.live_box.setChecked(False)
    with catch(session.refused, 30000):
        window.controls.auto_button.click()
    assert "REFUSED" in window.controls.outcome.text()
    with catch(session.imaging, 30000):
        session.set_imaging(zoom=2.0)
    assert "REFUSED" not in window.controls.outcome.text()  # its cause went


def test_a_supervised_proposal_is_shown_as_proposed_follows_reject_and_its_texts_end(window, qtbot, catch):
    from PySide6.QtWidgets import QApplication

    session, override, view3d = window.session, window.override, window.view3d
    window.controls.supervised_box.setChecked(True)
    with catch(session.proposal, 60000) as got:
        window.controls.auto_button.click()
    first = got.args[0]
    QApplication.processEvents()
    fibers, points = view3d.scene  # on the proposal, before any drag: the proposed fiber and its points
    assert np.allclose(fibers[0][0], first.candidate.centerline_um)
    assert set(points) == set(first.points_um) and all(np.allclose(points[g], first.points_um[g]) for g in points)
    assert all(set(v.targets) == {"N", "S"} for v in window.views)
    with catch(session.proposal, 60000) as got:
        override.reject_button.click()
        assert view3d.scene == ([], {})  # the rejected fiber goes at once
    second = got.args[0]
    QApplication.processEvents()
    assert second.candidate.entry["id"] != first.candidate.entry["id"]
    assert np.allclose(view3d.scene[0][0][0], second.candidate.centerline_um)  # the new one, not the first
    # S dragged to N's place and N to S's: the distances pass, the order does not, and it cannot be forced
    view = window.views[1]
    for g, other in (("S", "N"), ("N", "S")):
        target = view.targets[g]
        target.setPos(*second.points_px[other][1])
        target.sigPositionChangeFinished.emit(target)
    assert "order:" in override.warnings.text() and "all rules pass" not in override.warnings.text()
    override.force_box.setChecked(True)
    override.accept_button.click()
    assert "cannot be forced" in override.warnings.text() and override.session is not None  # still waiting
    override.reset_button.click()
    with catch(session.finished, 60000) as got:
        override.accept_button.click()
    assert got.args[0].outcome == "success", got.args[0].cause
    assert not window.statusBar().currentMessage().startswith("supervised")
    assert override.title.text() == "no proposal waiting" and not override.force_box.isChecked()
    window.controls.supervised_box.setChecked(False)  # a later unsupervised cycle: nothing of the supervised one
    with catch(session.finished, 60000):
        window.controls.auto_button.click()
    assert override.title.text() == "no proposal waiting" and override.warnings.text() == ""
    assert not override.force_box.isChecked() and not override.force_box.isEnabled()


def test_pause_and_stop_during_a_cycle_are_on_the_banner_and_the_progress_stays_where_it_ended(window, qtbot, catch):
    session, c, banner = window.session, window.controls, window.banner
    qtbot.waitUntil(lambda: banner.state == "ready", timeout=10000)
    with catch(session.step, 60000):
        c.auto_button.click()
    assert banner.state == "busy" and "auto-grasp cycle" in banner.text()
    c.pause_button.click()
    assert banner.state == "paused" and "PAUSED" in c.step_label.text()
    with catch(session.finished, 60000) as got:
        c.stop_button.click()
    assert banner.state == "stopped" and "auto-grasp cycle" in banner.text() and "every axis" in banner.text()
    result = got.args[0]
    assert result.outcome != "success"
    assert c.progress.value() < c.progress.maximum() and result.outcome in c.progress.text()
    c.pause_button.click()  # released: the stop still holds
    assert banner.state == "stopped" and banner.resume_button.isVisible()
    with catch(session.resumed, 10000):
        banner.resume_button.click()
    assert banner.state == "ready"


def test_cancelling_the_imaging_setup_takes_its_trial_overlays_with_it(window, qtbot, catch):
    wizard = window.imaging_setup()
    qtbot.addWidget(wizard)
    qtbot.waitUntil(lambda: bool(wizard.stats), timeout=30000)  # the preview's live analysis drew
    qtbot.waitUntil(lambda: _live_drawn(window) > 100, timeout=10000)
    from PySide6.QtCore import Qt

    qtbot.keyClick(wizard, Qt.Key.Key_Escape)  # STOP ALL, not a silent cancel
    assert window.session.station.stopped and wizard.isVisible()
    window.banner.resume_button.click()
    with catch(window.session.imaging, 10000):
        wizard.button(wizard.WizardButton.CancelButton).click()
    assert not wizard.isVisible() and not window.controls.live_box.isChecked()
    assert _live_drawn(window) == 0
    qtbot.wait(1500)
    assert _live_drawn(window) == 0


def test_moving_the_stage_takes_the_overlays_of_the_sample_where_it_was(window, qtbot, catch):
    """Detect's grasp points are on the sample where it lay: a stage jog or move moves the sample under
    them, so they go; a gripper's jog leaves the sample (and them) where they are."""
    view = window.views[0]
    with catch(window.session.detection, 30000):
        window.controls.detect_button.click()
    assert view.overlay_counts()[1] == 2
    window.devices.jog.emit("N.x", 10.0)
    assert view.overlay_counts()[1] == 2
    window.devices.jog.emit("stage.x", 50.0)
    assert view.overlay_counts() == (0, 0)
    with catch(window.session.detection, 30000):
        window.controls.detect_button.click()
    assert view.overlay_counts()[1] == 2
    window.devices.move_to.emit("rotary", 5.0)
    assert view.overlay_counts() == (0, 0)
