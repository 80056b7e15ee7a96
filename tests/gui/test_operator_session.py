"""An operator's session as one test (issue "operator trust", Deliver 10): start, calibrate and stop
during the calibration, detect, a supervised cycle with a rejected and an accepted proposal, a refused
cycle that moves nothing, a stop during a cycle, the window at 1280 x 800 and back, export."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QMessageBox

from tests.gui.conftest import _Catcher
from tests.gui.test_layout import layout_problems, settle

pytestmark = pytest.mark.slow

# Hang guards, not time limits: the cycles run on the simulated rig's unpaced clock, as fast as the
# machine computes them, and a loaded CI machine computes slowly (a first use compiles kernels).
HANG_MS = 240_000


class Outcomes:
    """The session's signals that end an action, counted, so that a wait can stop at whichever
    comes first and a failure says what the session said instead of "timeout"."""

    def __init__(self, qtbot, session):
        self.qtbot = qtbot
        self.signals = {name: _Catcher(qtbot, getattr(session, name))
                        for name in ("proposal", "finished", "refused", "step", "error", "status")}

    def count(self) -> dict[str, int]:
        return {name: len(c.seen) for name, c in self.signals.items()}

    def next(self, *names: str, since: dict[str, int]):
        """(name, args) of the first of ``names`` emitted after the counts ``since``."""
        def arrived():
            return any(len(self.signals[n].seen) > since[n] for n in names)
        try:
            self.qtbot.waitUntil(arrived, timeout=HANG_MS)
        except Exception:
            said = [a for n in ("status", "error", "refused") for a in self.signals[n].seen[-3:]]
            raise AssertionError(f"none of {names} came; the session last said {said}") from None
        for n in names:
            if len(self.signals[n].seen) > since[n]:
                return n, self.signals[n].seen[since[n]]
        raise AssertionError("unreachable")

    def auto_grasp_until(self, wanted: str, controls, *, before=None, after_miss=None, samples: int = 6):
        """Auto-grasp until a cycle emits ``wanted`` (its args): a fresh sample with nothing graspable
        ends its cycle before a step or a proposal, and the next sample is tried."""
        for _attempt in range(samples):
            self.qtbot.waitUntil(controls.auto_button.isEnabled, timeout=HANG_MS)  # (the rig free again)
            if before is not None:
                before()
            since = self.count()
            controls.auto_button.click()
            name, args = self.next(wanted, "finished", "refused", since=since)
            assert name != "refused", args
            if name == wanted:
                return args
            if after_miss is not None:
                after_miss()
        raise AssertionError(f"{samples} samples without a cycle's {wanted}")


def test_an_operators_session(open_window, qtbot, catch, tmp_path):
    window = open_window(321)
    session, c, banner = window.session, window.controls, window.banner
    rig = session.station.rig
    said = Outcomes(qtbot, session)
    qtbot.waitUntil(lambda: banner.state == "ready", timeout=HANG_MS)

    # -- calibrate W, and STOP ALL (Esc in the wizard) during the run ---------------------------------
    lights = (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent)
    wizard = window.calibrate()
    qtbot.addWidget(wizard)
    wizard.choose.combo.setCurrentText("W")
    wizard.next()
    qtbot.waitUntil(lambda: wizard.marker_page.isComplete(), timeout=HANG_MS)
    wizard.next()  # the preview
    wizard.next()  # the run
    qtbot.waitUntil(lambda: rig.calibration_light.on, timeout=HANG_MS)  # under way
    qtbot.keyClick(wizard, Qt.Key.Key_Escape)  # STOP ALL, the wizard stays open
    qtbot.waitUntil(lambda: wizard.result[1] is not None, timeout=HANG_MS)
    assert "cancelled" in wizard.result[1] and session.station.stopped and wizard.isVisible()
    assert banner.state == "stopped"
    wizard.reject()  # Cancel: the run already stopped, nothing finished to lose: closed (asked if there were)
    question = getattr(wizard, "discard_question", None)
    if question is not None:
        question.button(QMessageBox.StandardButton.Discard).click()
    qtbot.waitUntil(lambda: not wizard.isVisible(), timeout=HANG_MS)
    qtbot.waitUntil(lambda: (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent) == lights,
                    timeout=HANG_MS)  # the lights as before the wizard: no black views
    with catch(session.resumed, HANG_MS):
        banner.resume_button.click()

    # -- detect ---------------------------------------------------------------------------------
    with catch(session.detection, HANG_MS) as got:
        c.detect_button.click()
    assert got.args[0].candidates

    # -- supervised: reject the first proposal, accept the next --------------------------------------
    c.supervised_box.setChecked(True)
    for _sample in range(6):  # a sample whose only target the operator rejects ends its cycle: the next
        first = said.auto_grasp_until("proposal", c)[0]
        since = said.count()
        window.override.reject_button.click()
        name, args = said.next("proposal", "finished", "refused", since=since)
        assert name != "refused", args
        if name == "proposal":
            break
        assert args[0].outcome != "success", args[0]  # nothing grasped after its only target was rejected
    else:
        raise AssertionError("six samples without a second target to propose")
    centre = np.mean(np.asarray(first.candidate.centerline_um), axis=0)
    assert np.linalg.norm(np.mean(np.asarray(args[0].candidate.centerline_um), axis=0) - centre) > 1.0
    since = said.count()
    window.override.accept_button.click()
    name, args = said.next("finished", "refused", since=since)
    assert name == "finished" and args[0].outcome in ("success", "failure"), (name, args)
    c.supervised_box.setChecked(False)

    # -- a refused cycle moves nothing ------------------------------------------------------------
    qtbot.waitUntil(c.auto_button.isEnabled, timeout=HANG_MS)
    with catch(session.imaging, HANG_MS):
        session.set_imaging({"zoom": 3.0})
    qtbot.waitUntil(c.auto_button.isEnabled, timeout=HANG_MS)
    before = session.station.positions()
    since = said.count()
    c.auto_button.click()
    name, args = said.next("refused", "step", "finished", since=since)
    assert name == "refused" and "zoom" in args[0], (name, args)
    qtbot.waitUntil(c.auto_button.isEnabled, timeout=HANG_MS)
    assert session.station.positions() == before
    with catch(session.imaging, HANG_MS):
        session.set_imaging({"zoom": 2.0})

    # -- STOP ALL during a cycle ------------------------------------------------------------------
    # The operator pauses at the cycle's first step (on the cycle's own thread, so the simulated rig,
    # faster than a hand, is held at its next checkpoint for certain) and presses STOP ALL.
    station = session.station

    def pause_at_first_step(*_):
        station.pause(True)
        station.events.step.disconnect(pause_at_first_step)

    said.auto_grasp_until("step", c, before=lambda: station.events.step.connect(pause_at_first_step),
                          after_miss=lambda: station.events.step.disconnect(pause_at_first_step))
    qtbot.waitUntil(lambda: station.control.paused, timeout=HANG_MS)
    c.pause_button.click()  # the operator's Pause (the cycle already held): the window says so
    assert banner.state == "paused"
    with catch(session.finished, HANG_MS) as got:
        c.stop_button.click()
    assert got.args[0].outcome == "aborted" and banner.state == "stopped"
    c.pause_button.click()  # Pause released
    with catch(session.resumed, HANG_MS):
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
