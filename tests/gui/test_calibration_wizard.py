"""The calibration wizard on the simulated rig: marker check, trajectory preview in the 3D view, the run with
the tracked marker drawn live, the residual plot, accept / redo of rejected points, tip and save."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import FAST_CALIBRATION

pytestmark = pytest.mark.slow  # calibration runs in the wizard, ~30 s


def _x(item) -> np.ndarray:
    """A plot item's x data (pyqtgraph keeps None for an empty item)."""
    return np.asarray([] if item.xData is None else item.xData, dtype=float)


def _y(item) -> np.ndarray:
    return np.asarray([] if item.yData is None else item.yData, dtype=float)


@pytest.fixture
def window(open_window, tmp_path):
    w = open_window(321)
    w.session.calibration_settings = FAST_CALIBRATION  # the wizard's runs: a 3 x 3 x 3 grid
    return w


def _to_preview(wizard, qtbot, name: str):
    wizard.choose.combo.setCurrentText(name)
    wizard.next()  # -> marker check
    qtbot.waitUntil(lambda: wizard.marker_page.isComplete(), timeout=30000)
    assert "designated dot" in wizard.marker_page.result.text()
    wizard.next()  # -> the trajectory preview


def _wait_result(wizard, qtbot, not_this=None):
    qtbot.waitUntil(lambda: (wizard.result[0] is not None and wizard.result[0] is not not_this)
                    or wizard.result[1] is not None, timeout=120000)
    cal, error = wizard.result
    assert error is None, error
    return cal


def test_the_wizard_previews_runs_shows_residuals_redoes_accepts_and_saves(window, qtbot, catch, monkeypatch):
    import fibrobot_gui.widgets.calibration_job as calibration_job
    from fibrobot_core.calibration.camera_matrix import project
    from fibrobot_core.calibration.store import CalibrationStore

    # the simulated marker noise is drawn frame by frame: the run page's extra live frames (taken by the
    # wall clock) would make which points are outliers depend on the machine's speed: only the first point's here
    monkeypatch.setattr(calibration_job, "LIVE_FRAME_INTERVAL_S", 1e9)
    sim = window.session.station.bench.simulation
    # a marker misfound in some frames (as a vibrating jaw would give): the robust solve rejects those points
    sim.set_marker_noise(0.1, outlier_fraction=0.15, outlier_px=(4.0, 15.0), seed=7)
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    _to_preview(wizard, qtbot, "S")

    # the preview: S is calibrated, so its 27 planned positions are drawn in N's frame, where the
    # calibrations put them: each projects in every camera as S's own position does through S's matrices
    plan = wizard.plan
    assert plan["frame"] == "N" and len(plan["grid_um"]) == 27 and len(plan["validation_um"]) == 18
    frames = window.rig_frames
    view = window.view3d
    assert view.available, view.reason
    drawn = view.trajectory_actors[0].GetMapper().GetInput().GetPoints()
    drawn_um = view.from_display(np.array([drawn.GetPoint(i) for i in range(drawn.GetNumberOfPoints())]))
    assert np.allclose(drawn_um, plan["grid_um"], atol=0.01)
    own = frames.transfer(plan["grid_um"], "N", "S")  # back to S's frame: the grid about the planned centre
    assert np.allclose(own.mean(axis=0), plan["centre_um"], atol=1.0)
    for k in range(2):
        assert np.max(np.linalg.norm(project(frames["N"].matrices[k], plan["grid_um"])
                                     - project(frames["S"].matrices[k], own), axis=1)) < 0.5
    assert "N's frame" in view.label.GetInput()

    wizard.next()  # -> the run
    first = _wait_result(wizard, qtbot)
    assert first.manipulator == "S" and wizard.currentPage() is wizard.result_page
    # the run page drew the marker as the run tracked it, at every position where a camera found it
    calibration_points = first.observations
    for k in range(2):
        seen = [o.image_px[k] for o in calibration_points if o.image_px[k] is not None]
        x, y = wizard.run_page.track[k]["calibration"].getData()
        assert len(x) == len(seen) and np.allclose(np.column_stack([x, y]), seen)
        assert len(wizard.run_page.track[k]["validation"].getData()[0]) > 0
        assert wizard.run_page.images[k].image is not None  # the live view of the jaw

    # the residual plot: one point per measured position per camera, the rejected in their own item
    page = wizard.result_page
    assert "px RMS" in page.text.text() and "validation" in page.text.text()
    rejected_any = 0
    for k, cam in enumerate(first.cameras):
        kept, rejected = page.residual_items[k]["inliers"], page.residual_items[k]["rejected"]
        seen = [i for i, o in enumerate(first.observations) if o.image_px[k] is not None]
        assert len(_x(kept)) + len(_x(rejected)) == len(seen)
        assert sorted(_x(rejected).astype(int).tolist()) == sorted(cam.solve.rejected)
        assert sorted(np.concatenate([_x(kept), _x(rejected)]).astype(int).tolist()) == seen
        # the kept points' residuals are the ones the solve reports
        kept_px = np.array([cam.residuals_px[int(i)] for i in _x(kept)])
        assert np.allclose(np.maximum(kept_px, 1e-3), _y(kept), atol=1e-6)
        if len(_x(rejected)):
            assert _y(rejected).min() > FAST_CALIBRATION.threshold_px
        rejected_any += len(_x(rejected))
    assert rejected_any > 0  # the noise did make outliers: the accept / redo decision is asked for
    assert len(_x(page.validation_item)) == first.validation.points
    assert not page.isComplete() and not wizard.validateCurrentPage()  # a decision is needed
    assert "Rejected" in page.rejected_text.text()

    # redo: the whole run again; its result replaces the first and the plot follows it
    page.redo_button.click()
    assert wizard.currentPage() is wizard.run_page
    second = _wait_result(wizard, qtbot, not_this=first)
    assert wizard.runs_started == 2 and second is not first
    assert wizard.currentPage() is wizard.result_page
    for k, cam in enumerate(second.cameras):
        assert sorted(_x(page.residual_items[k]["rejected"]).astype(int).tolist()) == sorted(cam.solve.rejected)

    # Esc (or the window's X) on a finished calibration asks first; Cancel keeps it
    from PySide6.QtWidgets import QMessageBox

    qtbot.waitUntil(lambda: not wizard.running(), timeout=60000)  # (the grippers back after the run: motion too)
    wizard.reject()
    question = wizard.discard_question
    assert question.isVisible() and wizard.isVisible() and "not saved" in question.text()
    question.button(QMessageBox.StandardButton.Cancel).click()
    assert wizard.isVisible() and wizard.currentPage() is wizard.result_page and wizard.result[0] is second

    # accept (without the rejected points, if any) and on to the tip and the save
    if page.rejected():
        page.accept_button.click()
    else:
        wizard.next()
    assert wizard.currentPage() is wizard.save_page
    assert "marker-to-tip offset" in wizard.save_page.text.text()
    wizard.accept()
    saved = CalibrationStore(window.session.state.calibration_store).history("S")
    assert len(saved) == 1 and saved[0].path == wizard.saved_to
    assert np.allclose(saved[0].matrices[0], second.cameras[0].P, atol=1e-6)  # the redone run's, not the first's
    if any(c.solve.rejected for c in second.cameras):
        assert any("accepted by the operator" in n for n in saved[0].document["notes"])
    assert not view.trajectory_actors  # the preview is gone with the wizard
    sim.set_marker_noise(0.0)
    with catch(window.session.finished, 60000) as blocker:  # and the rig is ready for sequences again
        window.controls.auto_button.click()
    assert blocker.args[0].outcome in ("success", "failure", "nothing")


def test_cancel_stops_the_run_and_run_again_is_offered(window, qtbot):
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    _to_preview(wizard, qtbot, "N")
    assert wizard.plan["frame"] == "N"
    wizard.next()  # -> the run, cancelled at once: it stops at its next point
    wizard.run_page.cancel.click()
    qtbot.waitUntil(lambda: wizard.result[1] is not None, timeout=60000)
    assert "cancelled" in wizard.result[1]
    assert wizard.currentPage() is wizard.run_page and not wizard.run_page.isComplete()
    assert "Run again" in wizard.run_page.phase.text() and wizard.run_page.again.isEnabled()
    wizard.reject()  # nothing finished to lose: closed without a question
    assert not wizard.isVisible() and not hasattr(wizard, "discard_question")


def test_an_uncalibrated_manipulators_plan_is_drawn_in_its_own_frame(window, qtbot, monkeypatch):
    from fibrobot_core.automation.frames import RigFrames

    auto = window.session.station
    frames = auto.frames
    monkeypatch.setattr(auto, "frames", RigFrames({g: frames[g] for g in ("N", "S")}, frames.camera_names))
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    _to_preview(wizard, qtbot, "W")
    plan = wizard.plan
    assert plan["frame"] == "W"
    assert np.allclose(np.asarray(plan["grid_um"]).mean(axis=0), plan["centre_um"], atol=1e-6)  # W's own frame
    view = window.view3d
    assert "OWN frame" in view.label.GetInput() and "W's own frame" in wizard.preview_page.text.text()
    assert not view.holder_actor.GetVisibility()  # not mixed with N's frame's scene
    wizard.reject()
    assert not view.trajectory_actors and view.holder_actor.GetVisibility()


def test_a_saved_calibration_is_used_from_the_next_cycle_in_a_new_run_folder(window, qtbot, catch, stereo_calibration):
    """The wizard's Finish: the session takes the new calibration (checked first), the views get the
    new mapping, and the cycles after it go to a new run folder (one folder, one set of calibrations)."""
    from fibrobot_core.calibration.store import CalibrationStore

    session = window.session
    first_run = session.station.run.folder
    source = CalibrationStore(stereo_calibration).latest("S")
    with catch(session.run_started, 30000) as got:
        session.use_calibration(source.path)
    assert got.args[0] != str(first_run)
    assert "calibration of S in use" in window.log.toPlainText()
    import json

    doc = json.loads((first_run / "calibrations" / "S.json").read_text(encoding="utf-8"))
    assert doc == source.document  # the first run folder kept what its cycles used
    with catch(session.finished, 60000) as got:
        window.controls.auto_button.click()
    assert got.args[0].outcome in ("success", "failure", "nothing")
    # a calibration for another rig is refused, named, and the one in use kept
    bad = dict(source.document, rig={**source.document.get("rig", {}), "name": "another rig"})
    path = first_run.parent / "bad_S.json"
    path.write_text(json.dumps(bad), encoding="utf-8")
    with catch(session.error, 20000) as got:
        session.use_calibration(path)
    assert "not used" in got.args[0] and "another rig" in got.args[0]


def test_discarding_an_unsaved_calibration_takes_the_operators_yes(window, qtbot):
    from types import SimpleNamespace

    from PySide6.QtWidgets import QMessageBox

    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    wizard.result = (SimpleNamespace(manipulator="N"), None)  # as a finished run leaves it, not saved
    wizard.reject()
    assert wizard.isVisible() and "calibration of N" in wizard.discard_question.text()
    wizard.discard_question.button(QMessageBox.StandardButton.Discard).click()
    assert not wizard.isVisible() and wizard.saved_to is None


def test_the_wizard_zooms_to_the_chosen_zoom_before_it_checks_the_marker(window, qtbot):
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    zoom = wizard.choose.zoom
    assert zoom.isEnabled() and zoom.value() == pytest.approx(2.0, abs=0.01)  # the optics' zoom to begin with
    zoom.setValue(3.0)
    _to_preview(wizard, qtbot, "N")
    optics = window.session.station.bench.rig.optics
    assert optics.zoom() == pytest.approx(3.0, abs=0.01)
    assert wizard.plan["zoom"] == pytest.approx(3.0, abs=0.01) and "at zoom 3.00X" in wizard.preview_page.text.text()
    wizard.reject()


def test_esc_in_the_wizard_is_stop_all_and_cancel_stops_first_asks_then_puts_the_lights_back(window, qtbot, catch):
    """Issue 18: Esc with the wizard in front stops every axis and the run (the application's STOP ALL),
    and does not close the wizard; its Cancel stops a run first and asks; Discard puts the backlight,
    calibration light and zoom back as the wizard found them (the views were left black)."""
    from PySide6.QtCore import Qt
    from PySide6.QtWidgets import QMessageBox

    session = window.session
    rig = session.station.bench.rig
    with catch(session.imaging, 10000):
        session.set_imaging(backlight_percent=70.0)
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    _to_preview(wizard, qtbot, "N")
    from PySide6.QtCore import QObject, Slot

    class Positions(QObject):  # the devices table's news while the run holds the rig's thread
        xs: list = []

        @Slot(dict)
        def seen(self, positions):
            self.xs.append(tuple(round(positions.get(f"N.{a}", 0.0), 1) for a in "xyz"))
    positions = Positions()
    session.positions.connect(positions.seen)
    wizard.next()  # -> the run
    qtbot.waitUntil(lambda: wizard.run_page.bar.value() >= 3 or wizard.result[1] is not None, timeout=60000)
    assert wizard.result[1] is None, wizard.result[1]  # under way, not ended
    assert rig.backlight.intensity_percent == 0.0 and rig.calibration_light.on  # the calibration light
    # the devices table follows N through the run, not frozen (its news queued to the UI thread: waited for)
    qtbot.waitUntil(lambda: len(set(positions.xs)) >= 3 or wizard.result[1] is not None, timeout=60000)
    assert len(set(positions.xs)) >= 3 and wizard.result[1] is None, (positions.xs, wizard.result[1])
    wizard.activateWindow()
    qtbot.keyClick(wizard, Qt.Key.Key_Escape)  # the wizard has the focus
    assert session.station.stopped  # at once, from the UI thread
    qtbot.waitUntil(lambda: wizard.result[1] is not None, timeout=30000)  # the run ended where it was
    assert wizard.isVisible()  # Esc did not close the wizard
    assert window.banner.state == "stopped" and "calibration run of N" in window.banner.text()
    # Resume, run again, and Cancel this time: stopped first, then asked
    window.banner.resume_button.click()
    qtbot.waitUntil(lambda: not session.station.stopped, timeout=5000)
    wizard.run_page.again.click()
    qtbot.waitUntil(lambda: wizard.run_page.bar.value() >= 2 or wizard.result[1] is not None, timeout=60000)
    assert wizard.result[1] is None, wizard.result[1]
    wizard.button(wizard.WizardButton.CancelButton).click()
    assert session.station.stopped and wizard.isVisible()
    box = wizard.discard_question
    assert "Stopped the calibration run of N" in box.text()
    qtbot.waitUntil(lambda: not wizard.run_page.running, timeout=30000)
    with catch(session.imaging, 30000):
        box.button(QMessageBox.StandardButton.Discard).click()
    assert not wizard.isVisible()
    qtbot.waitUntil(lambda: rig.backlight.intensity_percent == 70.0 and not rig.calibration_light.on, timeout=10000)
