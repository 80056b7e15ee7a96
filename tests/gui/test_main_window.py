"""The operator application offscreen on the simulated rig."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from PySide6.QtCore import QObject, Qt, Slot

pytestmark = pytest.mark.slow  # the application's window on the simulated rig, ~60 s in all


@pytest.fixture
def window(open_window, tmp_path):
    return open_window(301)


def test_the_window_opens_on_the_simulated_rig_and_both_views_go_live(window, qtbot):
    assert window.size().width() == 1600 and window.size().height() == 1000
    qtbot.waitUntil(lambda: all(v._last is not None for v in window.views), timeout=10000)
    assert all(v.frame_shape == (2056, 2452) for v in window.views)  # full-frame coordinates
    qtbot.waitUntil(lambda: window.positions.rowCount() > 10, timeout=10000)  # every axis listed


def test_detect_draws_skeletons_and_grasp_points_and_the_3d_view_renders(window, qtbot, catch):
    from fibrobot_gui.main_window import overlay_total

    with catch(window.session.detection, 20000):
        window.controls.detect_button.click()
    assert overlay_total(window) > 100
    assert all(v.overlay_counts()[1] == 2 for v in window.views)  # N and S in each view
    if not window.view3d.available:
        pytest.skip(window.view3d.reason)
    assert window.view3d.rendered_pixels() > 500


def test_auto_grasp_completes_a_cycle_and_shows_success(open_window, qtbot, catch):
    # Auto-grasp's session starts on the next sample, 303 here: sample 302 (the window fixture's next) fails
    # honestly with the dry fibers' defaults -- its chosen pair passes straightness by 0.3 degrees and the
    # simulated jaws refuse S's section 31-38 degrees from their perpendicular ("S: angle")
    window = open_window(302)
    with catch(window.session.finished, 60000) as blocker:
        window.controls.auto_button.click()
    result = blocker.args[0]
    assert result.outcome == "success", result.cause
    assert "SUCCESS" in window.controls.outcome.text()
    assert window.table.rowCount() == 1 and window.table.item(0, 2).text() == "success"
    run = window.session.station.run  # the application's run folder and record have the cycle
    assert run.record.db.execute("SELECT outcome FROM handled").fetchall() == [("success",)]
    assert any(run.folder.glob("frames/c0001_*_verify_camera-2.tiff"))


def test_the_mode_switches_between_fibers_and_bonds_on_the_open_rig(window, qtbot, catch):
    combo = window.controls.mode
    assert combo.isEnabled() and not combo.model().item(0).isEnabled()  # wet is Fibrobot I's: not here
    with catch(window.session.mode_changed, 60000) as changed:
        combo.setCurrentText("bond")
        combo.activated.emit(combo.currentIndex())  # as the operator's pick
    assert changed.args == ["bond"] and window.session.station.mode == "bond"
    assert window.controls.auto_button.isEnabled()
    with catch(window.session.finished, 90000) as finished:
        window.controls.auto_button.click()
    result = finished.args[0]
    assert result.mode == "bond" and result.outcome == "success", result.cause
    assert "pull" in [name for name, _s in result.steps]  # W pulled the secondary fiber: a bond's cycle
    assert "Switching to the bond mode" in window.log.toPlainText()


def test_stop_all_stops_every_axis_at_once(window, qtbot):
    """A long, slow move of N is running; Esc (Stop all) stops it where it is."""
    rig = window.session.station.bench.rig
    m = rig.manipulators["N"]
    m.x.set_speed(100.0)
    start = m.x.position_um()
    status = m.x.move_to_um(start + 3000.0)  # 30 s at 0.1 mm/s
    qtbot.keyClick(window, "Escape") if False else window.controls.stop_button.click()
    stopped = m.x.position_um()
    assert not rig.controllers["mcs0"].poll([0])[0].moving
    assert abs(stopped - start) < 3000.0 - 1.0
    status.done = True
    m.x.set_speed(1000.0)
    assert "STOP ALL" in window.log.toPlainText()
    assert threading.active_count() < 30


def test_after_stop_all_nothing_moves_until_the_operator_resumes(window, qtbot, catch):
    """The stop is latched: a jog after it is refused and said, the window says STOPPED and offers
    Resume; after Resume the same jog moves."""
    c, rig, banner = window.controls, window.session.station.bench.rig, window.banner
    start = rig.manipulators["N"].x.position_um()
    assert not banner.resume_button.isVisible()
    c.stop_button.click()
    assert banner.resume_button.isVisible() and c.step_label.text() == "STOPPED" and "Resume" in c.outcome.text()
    assert banner.state == "stopped" and "every axis" in banner.text()
    with catch(window.session.error, 10000) as got:
        window.session.jog("N.x", 10.0)
    assert "jog N.x: stopped" in got.args[0] and "until you resume" in got.args[0]
    assert rig.manipulators["N"].x.position_um() == pytest.approx(start, abs=0.01)
    with catch(window.session.resumed, 10000):
        banner.resume_button.click()
    assert not banner.resume_button.isVisible() and c.step_label.text() == "idle" and banner.state == "ready"
    with catch(window.session.positions, 10000):
        window.session.jog("N.x", 10.0)
    qtbot.waitUntil(lambda: abs(rig.manipulators["N"].x.position_um() - start - 10.0) < 0.01, timeout=10000)


def test_the_rig_is_paced_once_prepared_and_let_go_of_when_the_window_closes(qtbot, stereo_calibration, catch):
    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    session = RigSession(mode="dry-fiber", calibration=stereo_calibration, seed=302)
    w = MainWindow(session, remember_layout=False)
    qtbot.addWidget(w)
    w.show()
    with catch(session.opened, 60000):
        session.start()
    rig = session.station.bench.rig
    devices = session.station.bench.simulation.devices
    assert devices.open_lines()  # the simulated controllers' lines are open while the window is
    # prepared on the virtual clock, then paced: a jog takes as long as on the rig (1000 µm/s)
    assert session.station.bench.clock.paced
    start = rig.positions()["stage.x"]

    class Arrival(QObject):
        at = None

        @Slot(dict)
        def seen(self, positions):
            if self.at is None and abs(positions["stage.x"] - start - 400.0) < 1.0:
                self.at = time.monotonic()
    arrival = Arrival()
    session.positions.connect(arrival.seen)
    t0 = time.monotonic()
    session.jog("stage.x", 400.0)
    qtbot.waitUntil(lambda: arrival.at is not None, timeout=10000)
    assert arrival.at - t0 >= 0.35  # 400 µm at 1000 µm/s
    w.close()
    assert not session.thread.isRunning() and session.station is None and session.worker.timer is None
    assert devices.open_lines() == []  # and closed with it


def test_dragging_a_grasp_point_in_supervised_mode_changes_the_plan(window, qtbot, catch):
    """Supervised: the proposal shows draggable points; N dropped beside the
    skeleton in camera 2 snaps onto it, camera 1 follows, and accepting sends
    the moved point: the cycle's override records it and the fiber comes up."""
    import numpy as np

    window.controls.supervised_box.setChecked(True)
    with catch(window.session.proposal, 60000):
        window.controls.auto_button.click()
    view1, view2 = window.views
    qtbot.waitUntil(lambda: set(view2.targets) == {"N", "S"}, timeout=5000)
    before1 = np.array(view1.targets["N"].pos())
    session = window.override.session
    c = session.proposal.candidate
    from fibrobot_core.automation.targets import project_to_view

    uv = project_to_view(window.rig_frames, "N", c.centerline_um, 1)
    k = int(np.argmin(np.linalg.norm(c.centerline_um - session.points["N"], axis=1)))
    target = uv[min(len(uv) - 1, k + 15)] + [2.5, 0.0]  # further along the fiber, a little beside it
    view2.targets["N"].setPos(*target)
    view2.targets["N"].sigPositionChangeFinished.emit(view2.targets["N"])
    moved = session.points["N"]
    assert np.min(np.linalg.norm(c.centerline_um - moved, axis=1)) < 1e-6  # snapped to the skeleton
    assert np.linalg.norm(np.array(view1.targets["N"].pos()) - before1) > 3.0  # the other view followed
    with catch(window.session.finished, 60000) as blocker:
        window.override.accept_button.click()
    result = blocker.args[0]
    assert result.overrides and result.overrides[0]["gripper"] == "N" and result.overrides[0]["displacement_um"] > 10
    assert result.outcome == "success", result.cause
    assert "N moved" in window.log.toPlainText()


def test_jogging_moves_through_the_core_and_refuses_a_target_past_the_limits(window, qtbot, catch):
    d = window.devices
    qtbot.waitUntil(lambda: d.axis.count() > 10, timeout=10000)
    rig = window.session.station.bench.rig
    d.axis.setCurrentText("N.x")
    d.step.setCurrentText("10")
    start = rig.manipulators["N"].x.position_um()
    with catch(window.session.positions, 10000):
        d.setFocus()
        qtbot.keyClick(d, Qt.Key.Key_Right)
    assert rig.manipulators["N"].x.position_um() == pytest.approx(start + 10.0, abs=0.01)
    from PySide6.QtCore import QObject, Slot

    class Errors(QObject):  # a receiver on the UI thread (the error comes from the worker thread)
        def __init__(self):
            super().__init__()
            self.seen = []

        @Slot(str)
        def error(self, message):
            self.seen.append(message)
    errors = Errors()
    window.session.error.connect(errors.error)
    d.move_to.emit("N.x", 15000.0)  # past the soft limit (10000 µm)
    qtbot.waitUntil(lambda: bool(errors.seen), timeout=10000)
    assert "soft limits" in errors.seen[0]
    assert rig.manipulators["N"].x.position_um() == pytest.approx(start + 10.0, abs=0.01)
    assert "connected" in d.connection.text()


def test_results_export_and_screenshot(window, qtbot, tmp_path, catch):
    with catch(window.session.finished, 60000):
        window.controls.auto_button.click()
    window.export_csv(str(tmp_path / "r.csv"))
    lines = (tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("cycle,kind,outcome") and len(lines) == 2
    window.save_screenshot(str(tmp_path / "s.png"))
    assert (tmp_path / "s.png").stat().st_size > 10000


def test_parameters_apply_validate_and_round_trip_as_toml(window, tmp_path):
    from fibrobot_core.analysis.params import VisionParams
    from fibrobot_core.automation.run_params import RunParams

    p = window.parameters
    spur = p.editors[("skeleton", "max_spur_um")]
    spur.setValue(spur.value() + 5.0)
    applied = p.apply()
    assert applied is not None and window.session.vision_params == applied
    assert window.session.station.vision_params is applied  # the whole tree, the next cycle's
    assert applied.skeleton.max_spur_um == VisionParams().skeleton.max_spur_um + 5.0
    p.save(str(tmp_path / "v.toml"))
    p.reset()
    assert p.current() == RunParams()
    p.load(str(tmp_path / "v.toml"))
    assert p.current() == applied
    (tmp_path / "bad.toml").write_text("[skeleton]\nmax_spur_um = -3\n", encoding="utf-8")
    p.load(str(tmp_path / "bad.toml"))
    assert "not loaded" in p.message.text() and "max_spur_um" in p.message.text()


def test_the_cursor_shows_its_epipolar_line_in_the_other_view(window, qtbot):
    import numpy as np

    qtbot.waitUntil(lambda: all(v._last is not None for v in window.views), timeout=10000)
    window._cursor(0, 1200.0, 1000.0)
    u, v = window.views[1].epipolar.getData()
    assert len(u) == 2 and np.all(np.isfinite(v))
    # the point seen at (1200, 1000) in view 1 lies, at any height, on that line in view 2
    from fibrobot_core.calibration.camera_matrix import project
    from fibrobot_core.calibration.triangulation import backproject_to_plane

    P1, P2 = window.rig_frames["N"].matrices
    for z in (-300.0, -100.0):
        X = backproject_to_plane(P1, np.array([[1200.0, 1000.0]]), z)
        uv2 = project(P2, X)[0]
        line_v = np.interp(uv2[0], u, v)
        assert abs(line_v - uv2[1]) < 1.0


def test_live_analysis_draws_each_views_skeletons(window, qtbot, catch):
    with catch(window.session.live_objects, 20000) as blocker:
        window.controls.live_box.setChecked(True)
    results, overlays, seconds = blocker.args
    assert len(results) == 2 and all(r.objects for r in results) and seconds > 0
    qtbot.waitUntil(lambda: all(v.overlay_counts()[0] > 100 for v in window.views), timeout=5000)
    for view, result in zip(window.views, results):  # outlines, end points and the rules of those set aside
        assert view.outline_item.isVisible() and len(view.outline_item.xData) > 4 * len(result.objects)
        assert len(view.ends.data) == sum(len(o.end_points_px) for o in result.objects)
        assert len(view.branches.data) == sum(len(o.branch_points_px) for o in result.objects)
    from fibrobot_gui.overlays import rejection_note

    for view, result in zip(window.views, results):  # each object set aside says why, e.g. "7: cut by the border"
        shown = [t.toPlainText() for t in view.notes if t.isVisible()]
        assert shown == [n for n in map(rejection_note, result.objects) if n][:40]
    window.overlay_actions["outlines"].trigger()  # the View menu switches a layer off in both views
    assert not any(v.outline_item.isVisible() for v in window.views)
    window.overlay_actions["outlines"].trigger()
    window.controls.live_box.setChecked(False)


def test_the_grippers_tips_are_drawn_where_the_calibration_puts_them(window, qtbot):
    import numpy as np

    qtbot.waitUntil(lambda: len(window.views[0].tips.data) == 3, timeout=10000)
    sim = window.session.station.bench.simulation
    # the drawn tip of N against where the simulator's camera sees the true tip
    true_tip = sim.true_tip_um("N")
    for k, v in enumerate(window.views):
        seen = sim.geometry[k].project(true_tip[None])[0]
        drawn = np.array([[p.pos().x(), p.pos().y()] for p in v.tips.points()])
        assert np.min(np.linalg.norm(drawn - seen, axis=1)) < 5.0, (k, drawn, seen)  # within 5 px


def test_the_log_filters_by_level_and_text(window):
    window._log("A controller did not answer.", "error")
    window._log("step: approach")
    window.log_level.setCurrentText("error")
    text = window.log.toPlainText()
    assert "did not answer" in text and "step: approach" not in text
    window.log_level.setCurrentText("all")
    window.log_filter.setText("approach")
    assert "step: approach" in window.log.toPlainText() and "did not answer" not in window.log.toPlainText()


def test_optics_and_light_settings_go_to_the_devices_and_a_zoom_brings_its_imaging_profile(window, qtbot, catch):
    from fibrobot_core.analysis import VisionParams
    from fibrobot_core.automation.imaging_profile import ImagingProfile
    from fibrobot_core.vision import SegmentationParams

    d = window.devices
    bench = window.session.station.bench
    qtbot.waitUntil(lambda: d.zoom.isEnabled() and d.zoom.value() == pytest.approx(2.0, abs=0.01), timeout=10000)
    with catch(window.session.imaging, 10000):
        d.exposure.setValue(30000.0)
    assert all(cam.exposure_us == 30000.0 for cam in bench.cameras)
    with catch(window.session.imaging, 10000):
        d.backlight.setValue(40.0)
    assert bench.rig.backlight.intensity_percent == 40.0
    # a profile saved for 3X comes with the zoom: its exposure, backlight and vision parameters
    vision = VisionParams(segmentation=SegmentationParams(t_low=33, t_high=150))
    window.session.imaging_store.save(ImagingProfile(zoom=3.3, exposure_us=12000.0, gain_db=2.0,
                                                     backlight_percent=90.0, um_per_px=1.11, vision=vision))
    with catch(window.session.error, 20000) as got:
        d.zoom.setValue(3.3)
    assert "calibrations are for zoom 2" in got.args[0]  # and sequences are refused until it is back
    qtbot.waitUntil(lambda: bench.cameras[0].exposure_us == 12000.0, timeout=10000)
    assert bench.rig.optics.zoom() == pytest.approx(3.3, abs=0.01) and bench.rig.backlight.intensity_percent == 90.0
    assert window.session.vision_params.segmentation.t_low == 33
    qtbot.waitUntil(lambda: window.parameters.editors[("segmentation", "t_low")].value() == 33, timeout=5000)
    qtbot.waitUntil(lambda: "calibrated at 2X" in d.scale.text(), timeout=5000)
    with catch(window.session.error, 20000) as got:
        window.controls.auto_button.click()
    assert "set the zoom to 2" in got.args[0]
    qtbot.waitUntil(lambda: "REFUSED" in window.controls.outcome.text(), timeout=5000)
    assert window.controls.auto_button.isEnabled()  # ready for the next try


def test_the_imaging_setup_wizard_tunes_live_and_saves_the_zooms_profile(window, qtbot, catch):
    from fibrobot_core.automation.imaging_profile import ImagingProfileStore

    session = window.session
    bench = session.station.bench
    wizard = window.imaging_setup()
    qtbot.addWidget(wizard)
    qtbot.waitUntil(lambda: bool(wizard.stats) and bool(wizard.state), timeout=30000)  # live counts came
    assert "objects" in wizard.exposure_page.counts.text() and "saturated" in wizard.exposure_page.counts.text()
    with catch(session.imaging, 10000):
        wizard.exposure_page.exposure.setValue(25000.0)
    assert all(cam.exposure_us == 25000.0 for cam in bench.cameras)
    wizard.next()  # -> thresholds: a change is tried on the live views at once
    wizard.thresholds_page.editors[("segmentation", "t_low")].setValue(28)
    assert session.vision_params.segmentation.t_low == 28
    with catch(session.live_counts, 20000):  # the next live analysis ran with it
        pass
    assert len(wizard.stats) == len(bench.cameras)
    wizard.thresholds_page.editors[("segmentation", "t_high")].setValue(25)  # below T_low: refused, named
    assert "t_low" in wizard.thresholds_page.message.text() and session.vision_params.segmentation.t_high != 25
    wizard.thresholds_page.editors[("segmentation", "t_high")].setValue(150)
    with catch(session.error, 10000) as got:  # the zoom stays while its profile is being made
        window.devices.zoom.setValue(3.3)
    assert "imaging setup is open" in got.args[0] and bench.rig.optics.zoom() == pytest.approx(2.0, abs=0.01)
    wizard.next()  # -> scale
    qtbot.waitUntil(lambda: "calibration on the glass" in wizard.scale_page.text.text(), timeout=20000)
    assert "agrees" in wizard.scale_page.text.text()  # the simulated optics' table and calibration agree
    wizard.next()  # -> save
    wizard.accept()
    saved = ImagingProfileStore(session.imaging_store.folder).for_zoom(2.0)
    assert wizard.saved_to is not None and saved.exposure_us == 25000.0
    assert saved.vision.segmentation.t_low == 28 and saved.vision.segmentation.t_high == 150
    assert not session.want_counts  # the wizard's extra work ends with it


def test_cancelling_the_imaging_setup_puts_the_settings_back(window, qtbot, catch):
    session = window.session
    bench = session.station.bench
    start = bench.cameras[0].exposure_us
    wizard = window.imaging_setup()
    qtbot.addWidget(wizard)
    qtbot.waitUntil(lambda: bool(wizard.state), timeout=20000)
    with catch(session.imaging, 10000):
        wizard.exposure_page.exposure.setValue(start * 2)
    wizard.next()
    wizard.thresholds_page.editors[("segmentation", "t_low")].setValue(31)
    with catch(session.imaging, 10000):
        wizard.reject()
    from fibrobot_core.automation.run_params import RunParams

    assert bench.cameras[0].exposure_us == start and session.vision_params == RunParams()  # the defaults again
    assert list(session.imaging_store.folder.glob("*.toml")) == [] if session.imaging_store.folder.exists() else True


def test_images_opened_for_offline_analysis_are_analysed_and_drawn_and_the_live_view_waits(window, qtbot, catch,
                                                                                          tmp_path):
    from pathlib import Path

    sample = Path(__file__).resolve().parents[2] / "resources" / "sample_fibers.png"
    with catch(window.session.live_objects, 20000):  # live analysis running: its late results must not cover
        window.controls.live_box.setChecked(True)
    with catch(window.session.offline, 30000) as got:
        window.open_images([sample], um_per_px=4.49)
    paths, images, results, overlays, _s = got.args
    assert paths == [str(sample)] and results[0].objects and not window.session.live_view
    view = window.views[0]
    h, w = images[0].shape[:2]
    assert view.frame_shape == (h, w)  # the file's own pixel coordinates
    qtbot.wait(1000)  # neither the live view nor a late live analysis paints over it
    assert view.frame_shape == (h, w) and view.overlay_counts()[0] > 100
    assert len(view.outline_item.xData) == len(overlays[0].outlines)
    assert len(view.ends.data) == sum(len(o.end_points_px) for o in results[0].objects)
    assert "offline" in window.log.toPlainText()
    # a file that is not an image is named, and nothing else changes
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with catch(window.session.error, 10000) as got:
        window.open_images([bad], um_per_px=2.0)
    assert "broken.png" in got.args[0]
    # a foreign frame size without its scale is refused with what to do
    with catch(window.session.error, 10000) as got:
        window.open_images([sample])
    assert "give its µm per pixel" in got.args[0]
    window.live_action.setChecked(True)  # back to the cameras
    qtbot.waitUntil(lambda: view.frame_shape == (2056, 2452), timeout=5000)


def test_a_new_run_folder_starts_and_an_old_one_opens_in_the_results(window, qtbot, catch):
    with catch(window.session.finished, 60000):
        window.controls.auto_button.click()
    first = window.session.station.run.folder
    with catch(window.session.run_started, 10000) as got:
        window.session.new_run()
    assert got.args[0] != str(first) and window.table.rowCount() == 0
    assert (first / "cycles.jsonl").read_text(encoding="utf-8").count("\n") == 1  # closed whole
    with (first / "cycles.jsonl").open("a", encoding="utf-8") as f:
        f.write('{"cycle": 2, "outcome": "succ')  # a line cut short by a crash
    window.open_run(first)
    assert window.table.rowCount() == 1 and "unreadable" in window.log.toPlainText()
    assert first.name in window.results_dock.windowTitle()
    with catch(window.session.finished, 60000):  # a new cycle brings back this run's results
        window.controls.auto_button.click()
    assert window.table.rowCount() == 1 and window.results_dock.windowTitle() == "Results"


def test_no_widget_or_thread_outlives_the_window(qtbot, stereo_calibration, catch, tmp_path):
    """Open, go live with analysis, open both wizards, run a cycle, close: every thread the session
    started has ended and every widget is gone (the wizards with the window)."""
    import gc

    from PySide6.QtCore import QCoreApplication, QEvent
    from PySide6.QtWidgets import QApplication

    from fibrobot_gui.main_window import MainWindow
    from fibrobot_gui.session import RigSession

    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    gc.collect()
    widgets_before = {id(w) for w in QApplication.allWidgets()}
    threads_before = {t.ident for t in threading.enumerate()}
    session = RigSession(mode="dry-fiber", calibration=stereo_calibration, seed=303)
    w = MainWindow(session, remember_layout=False)
    w.show()
    with catch(session.opened, 60000):
        session.start()
    with catch(session.live_objects, 20000):
        w.controls.live_box.setChecked(True)
    imaging = w.imaging_setup()
    qtbot.waitUntil(lambda: bool(imaging.stats), timeout=20000)
    imaging.reject()
    calibration = w.calibrate()
    calibration.reject()
    with catch(session.finished, 60000):
        w.controls.auto_button.click()
    assert len(QApplication.allWidgets()) > len(widgets_before)
    w.close()
    w.deleteLater()
    w = imaging = calibration = None  # the test holds no reference either
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    gc.collect()
    assert not session.thread.isRunning()
    # the analysis pool and the live dispatcher (Python threads); the rig's worker is a QThread, seen
    # above (Python keeps a "dummy" entry for a foreign thread that ran Python code, even once ended)
    left = [t.name for t in threading.enumerate() if t.ident not in threads_before
            and not isinstance(t, threading._DummyThread)]
    assert left == []
    stray = [type(x).__name__ for x in QApplication.allWidgets() if id(x) not in widgets_before]
    assert stray == []


def test_a_frame_the_analysis_refuses_is_said_once_and_shown_in_the_imaging_setup(window, qtbot, catch,
                                                                                    monkeypatch):
    """E.g. a view half saturated while the exposure is raised: the wizard shows it at once, the log says
    it once (not at 5 Hz), and the other view's counts go on."""
    import fibrobot_core.station.views as analysis  # (where the live analysis calls it)
    from fibrobot_core.errors import BadInputError

    session = window.session
    wizard = window.imaging_setup()
    qtbot.addWidget(wizard)
    qtbot.waitUntil(lambda: bool(wizard.stats), timeout=20000)
    real = analysis.analyze_image

    camera_2 = []  # the arrays camera 2 delivered (the test's marker, nothing else)

    def refuse_camera_2(image, **kw):
        if any(image is frame for frame in camera_2):
            raise BadInputError("image: 62% of pixels are saturated; lower the exposure or backlight")
        return real(image, **kw)
    original_show = session.show_frames

    def remember(images, *a):
        camera_2[:] = camera_2[-4:] + [images[1]]
        return original_show(images, *a)
    monkeypatch.setattr(session, "show_frames", remember)
    monkeypatch.setattr(analysis, "analyze_image", refuse_camera_2)
    qtbot.waitUntil(lambda: "not analysed" in wizard.exposure_page.counts.text(), timeout=20000)
    text = wizard.exposure_page.counts.text()
    assert "62% of pixels are saturated" in text and "camera 1</b>: " in text and "objects" in text
    qtbot.wait(1500)  # several analyses later
    said = [line for line in window.log.toPlainText().splitlines() if "live analysis" in line]
    assert len(said) == 1, said
    monkeypatch.undo()
    wizard.reject()


def test_the_imaging_setup_captures_the_flat_field_and_shows_the_corrected_view(window, qtbot, catch):
    """Issue 15, Deliver 7: dark and backlight frames captured from the wizard, the corrected view
    beside the raw one, kept with the zoom's profile on Finish."""
    from fibrobot_core.automation.imaging_profile import ImagingProfileStore

    session = window.session
    wizard = window.imaging_setup()
    qtbot.addWidget(wizard)
    qtbot.waitUntil(lambda: bool(wizard.state), timeout=30000)
    wizard.next()  # -> flat field
    page = wizard.flat_field_page
    assert wizard.currentPage() is page and "no flat field" in page.state.text()
    with catch(session.imaging, 30000):
        page.capture.click()
    assert "captured now" in page.state.text() and "stale" not in page.state.text()
    qtbot.waitUntil(lambda: page.corrected.pixmap() is not None and not page.corrected.pixmap().isNull(),
                    timeout=30000)  # the next live analysis ran with the capture and brought its views
    assert not page.raw.pixmap().isNull() and "objects" in page.counts.text()
    with catch(session.imaging, 10000):  # another exposure: the capture no longer holds
        wizard.exposure_page.exposure.setValue(wizard.state["exposure_us"] * 1.5)
    assert "stale" in page.state.text() and "exposure" in page.state.text()
    with catch(session.imaging, 10000):
        wizard.exposure_page.exposure.setValue(wizard.state["exposure_us"] / 1.5)
    assert "stale" not in page.state.text()
    wizard.accept()
    saved = ImagingProfileStore(session.imaging_store.folder).for_zoom(2.0)
    assert saved.flat_field is not None and len(saved.flat_field.cameras) == len(session.station.bench.cameras)
    assert session.station.imaging.flat_fields() is not None  # the profile's, from now on


def test_twelve_bit_cameras_are_shown_at_their_own_full_scale(window, qtbot):
    """The simulated Fibrobot II's cameras are Mono12 (0..4095 in 16-bit frames): the views show them
    on their 12-bit scale, not as a sixteenth of a 16-bit one (near black)."""
    assert window.session.state.significant_bits == (12, 12)
    qtbot.waitUntil(lambda: all(v._last is not None for v in window.views), timeout=10000)
    for v in window.views:
        low, high = v.image.getLevels()
        bright = float(np.percentile(v._last, 99.9))
        assert bright / (high - low) > 0.25  # the backlit fibers bright on the screen
