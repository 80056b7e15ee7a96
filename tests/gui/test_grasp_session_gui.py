"""Auto-grasp runs a session (issue 20): its goal set in the control panel, its progress and why it
ended or paused shown, the skipped targets listed with their causes beside the results, Clear; a
stop pauses the session and Auto-grasp resumes it with its counts.  The simulated rig unpaced (its
clock virtual); the grasps fail honestly where asked (the simulated judge made strict)."""

from __future__ import annotations

import dataclasses

import pytest
from PySide6.QtCore import QObject, Slot

pytestmark = pytest.mark.slow  # the application's window on the simulated rig

HANG_MS = 180_000  # a hang guard, not a time limit


@pytest.fixture
def window(open_window):
    return open_window(3)


def _fail_grasps(window):
    handling = window.session.station.bench.simulation.handling
    handling.judge = dataclasses.replace(handling.judge, max_angle_deg=0.0)  # no fiber lies square enough


def test_a_session_of_failing_grasps_lists_its_skipped_targets_and_clear_empties_the_list(window, qtbot):
    c = window.controls
    assert c.goal() == (1, 1)  # one click, one cycle, unless asked for more
    _fail_grasps(window)
    c.until_box.setValue(1)
    c.attempts_box.setValue(2)
    qtbot.waitUntil(c.auto_button.isEnabled, timeout=HANG_MS)
    c.auto_button.click()
    qtbot.waitUntil(lambda: "session ended" in c.session_text, timeout=HANG_MS)
    assert "2 attempts made (at most 2), 0 succeeded" in c.session_text
    assert c.session_text.startswith("session: 0 of 1 succeeded, 2 of at most 2 attempts")
    assert "session ended" in c.outcome.text() and "FAILURE" in c.outcome.text()  # and the last cycle's
    assert c.auto_button.isEnabled() and window.table.rowCount() == 2
    panel = window.skipped
    qtbot.waitUntil(lambda: panel.list.count() == 2, timeout=10000)
    assert all("did not come up" in panel.list.item(k).text() for k in range(2))
    tabs = window.results_tabs
    assert tabs.tabText(tabs.indexOf(panel)) == "Skipped (2)"
    assert "skipped for the rest of this sample" in window.log.toPlainText()
    assert panel.clear_button.isEnabled()
    panel.clear_button.click()
    qtbot.waitUntil(lambda: panel.list.count() == 0, timeout=10000)
    assert tabs.tabText(tabs.indexOf(panel)) == "Skipped" and not panel.clear_button.isEnabled()
    assert len(window.session.station.skips) == 0


def test_a_stop_pauses_the_session_and_auto_grasp_resumes_it_with_its_counts(window, qtbot):
    c = window.controls
    c.until_box.setValue(1)
    c.attempts_box.setValue(0)  # no attempt limit

    class StopAtDescend(QObject):  # the operator's STOP ALL, on the UI thread, once the tips come down
        done = False

        @Slot(str, int, int)
        def step(self, name, index, total):
            if name == "descend" and not self.done:
                self.done = True
                window._stop_all()
    stopper = StopAtDescend()
    window.session.step.connect(stopper.step)
    qtbot.waitUntil(c.auto_button.isEnabled, timeout=HANG_MS)
    c.auto_button.click()
    qtbot.waitUntil(lambda: "session paused" in c.session_text, timeout=HANG_MS)
    assert stopper.done and "press Resume" in c.session_text
    assert c.auto_button.isEnabled() and window.session.grasp_session.state == "paused"
    window.session.resume()
    qtbot.waitUntil(lambda: not window.session.station.stopped, timeout=10000)
    c.auto_button.click()  # resumes the paused session, on the same sample
    qtbot.waitUntil(lambda: "session ended" in c.session_text, timeout=HANG_MS)
    gs = window.session.grasp_session
    assert gs.goal_met and gs.cycles >= 2 and gs.attempts[0].outcome == "aborted"  # its counts carried on
    assert "goal met" in c.session_text and c.session_text.startswith("session: 1 of 1 succeeded")
