"""An operator's session as one test (issue "operator trust", Deliver 10): start, calibrate and stop
during the calibration, detect, a supervised cycle with a rejected and an accepted proposal, a refused
cycle that moves nothing, a stop during a cycle, the window at 1280 x 800 and back, export."""

from __future__ import annotations

import csv

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QMessageBox

from tests.gui.conftest import _Catcher
from tests.gui.test_layout import layout_problems, settle

pytestmark = pytest.mark.slow


def test_an_operators_session(open_window, qtbot, catch, tmp_path):
    window = open_window(321)
    session, c, banner = window.session, window.controls, window.banner
    rig = session.station.rig
    qtbot.waitUntil(lambda: banner.state == "ready", timeout=20000)

    # -- calibrate W, and STOP ALL (Esc in the wizard) during the run ---------------------------------
    lights = (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent)
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    wizard.choose.combo.setCurrentText("W")
    wizard.next()
    qtbot.waitUntil(lambda: wizard.marker_page.isComplete(), timeout=30000)
    wizard.next()  # the preview
    wizard.next()  # the run
    qtbot.waitUntil(lambda: rig.calibration_light.on, timeout=30000)  # under way
    qtbot.keyClick(wizard, Qt.Key.Key_Escape)  # STOP ALL, the wizard stays open
    qtbot.waitUntil(lambda: wizard.result[1] is not None, timeout=60000)
    assert "cancelled" in wizard.result[1] and session.station.stopped and wizard.isVisible()
    assert banner.state == "stopped"
    wizard.reject()  # Cancel: the run already stopped, nothing finished to lose: closed (asked if there were)
    question = getattr(wizard, "discard_question", None)
    if question is not None:
        question.button(QMessageBox.StandardButton.Discard).click()
    qtbot.waitUntil(lambda: not wizard.isVisible(), timeout=10000)
    qtbot.waitUntil(lambda: (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent) == lights,
                    timeout=20000)  # the lights as before the wizard: no black views
    with catch(session.resumed, 10000):
        banner.resume_button.click()

    # -- detect ---------------------------------------------------------------------------------
    with catch(session.detection, 60000) as got:
        c.detect_button.click()
    assert got.args[0].candidates

    # -- supervised: reject the first proposal, accept the next --------------------------------------
    c.supervised_box.setChecked(True)
    proposals, ended = _Catcher(qtbot, session.proposal), _Catcher(qtbot, session.finished)
    for _attempt in range(4):  # a fresh sample with nothing graspable ends its cycle without a proposal
        qtbot.waitUntil(c.auto_button.isEnabled, timeout=60000)  # (the rig free again after Detect)
        n_proposals, n_ended = len(proposals.seen), len(ended.seen)
        c.auto_button.click()
        qtbot.waitUntil(lambda p=n_proposals, e=n_ended: len(proposals.seen) > p or len(ended.seen) > e,
                        timeout=90000)
        if len(proposals.seen) > n_proposals:
            break
    first = proposals.seen[-1][0]
    with catch(session.proposal, 60000) as got:
        window.override.reject_button.click()
    assert got.args[0].candidate.entry["id"] != first.candidate.entry["id"]
    with catch(session.finished, 60000) as got:
        window.override.accept_button.click()
    assert got.args[0].outcome in ("success", "failure"), got.args[0].cause
    c.supervised_box.setChecked(False)

    # -- a refused cycle moves nothing ------------------------------------------------------------
    with catch(session.imaging, 10000):
        session.set_imaging({"zoom": 3.0})
    qtbot.wait(300)
    before = session.station.positions()
    with catch(session.refused, 20000) as got:
        c.auto_button.click()
    assert "zoom" in got.args[0]
    qtbot.wait(500)
    assert session.station.positions() == before
    with catch(session.imaging, 10000):
        session.set_imaging({"zoom": 2.0})

    # -- STOP ALL during a cycle ------------------------------------------------------------------
    with catch(session.step, 60000):
        c.auto_button.click()
    c.pause_button.click()  # (held at its next step: the simulated rig runs faster than a hand)
    with catch(session.finished, 60000) as got:
        c.stop_button.click()
    assert got.args[0].outcome == "aborted" and banner.state == "stopped"
    c.pause_button.click()
    with catch(session.resumed, 10000):
        banner.resume_button.click()

    # -- 1280 x 800 and back ------------------------------------------------------------------------
    for size in ((1280, 800), (1600, 1000)):
        window.resize(*size)
        settle(qtbot)
        assert layout_problems(window) == [], size

    # -- export what the table shows --------------------------------------------------------------------
    QApplication.processEvents()
    out = tmp_path / "results.csv"
    window.export_csv(str(out))
    rows = list(csv.reader(out.open(encoding="utf-8")))
    assert len(rows) - 1 == window.results_panel.rowCount() >= 2  # the supervised cycle and the stopped one
    assert [r[2] for r in rows[1:]][-1] == "aborted"
