"""The operator's log (issue 18): plain sentences with the time of day, levels that match (a failure
is an error, an override information), no raw ``key=value``, ``None`` or Python dicts."""

from __future__ import annotations

import datetime as dt
import re

import pytest

from fibrobot_gui.log_sentences import cycle_summary, sentence

LINE = re.compile(r"^(\d\d):(\d\d):(\d\d)  (info|warning|error)\s+(\S.*)$")

# the cycle's event documents as the sequence emits them (fibrobot_core.automation.sequence)
EVENTS = [
    {"event": "step", "mode": "dry-fiber", "t_s": 12.5, "step": "detect"},
    {"event": "detected", "mode": "dry-fiber", "t_s": 13.0, "objects": 14, "graspable": 3},
    {"event": "skipped", "mode": "dry-fiber", "t_s": 13.1, "target": 4, "reason": "too close to the border"},
    {"event": "chosen", "mode": "dry-fiber", "t_s": 13.1, "target": 7},
    {"event": "turned", "mode": "dry-fiber", "t_s": 14.0, "angle_deg": -15.0, "stage_deg": -15.0,
     "why": "the fiber across the grasp line"},
    {"event": "warning", "mode": "dry-fiber", "t_s": 14.2,
     "message": "target's reconstruction is uncertain up to 40 µm"},
    {"event": "decision", "mode": "dry-fiber", "t_s": 15.0, "action": "accept", "target": 7, "overrides": []},
    {"event": "decision", "mode": "dry-fiber", "t_s": 15.0, "action": "override", "target": 7,
     "overrides": [{"gripper": "N", "before_um": [1.0, 2.0, 3.0], "after_um": [4.0, 5.0, 6.0],
                    "displacement_um": 41.7, "source": "view 1 (u, v)", "warnings": [], "forced": True}]},
    {"event": "decision", "mode": "dry-fiber", "t_s": 15.0, "action": "reject", "target": 7, "overrides": []},
    {"event": "predicted", "mode": "dry-fiber", "t_s": 16.0, "target": 7,
     "why": "re-imaged object not graspable as seen now; grasp points predicted by the calibrated axis"},
    {"event": "grasp points", "mode": "dry-fiber", "t_s": 16.5,
     "tips_um": {"N": [120.04, -33.0, -250.0], "S": [900.0, 10.0, -250.0], "W": None}},
    {"event": "verified", "mode": "dry-fiber", "t_s": 30.0, "outcome": "success", "cause": None},
    {"event": "verified", "mode": "dry-fiber", "t_s": 30.0, "outcome": "failure", "cause": "N did not hold the fiber"},
    {"event": "fault", "mode": "dry-fiber", "t_s": 31.0,
     "cause": "N.x: connection lost (timeout): reconnect the controller"},
    {"event": "aborted", "mode": "dry-fiber", "t_s": 31.0, "cause": "STOP ALL pressed"},
    {"event": "failure", "mode": "dry-fiber", "t_s": 31.0, "cause": "no collision-free path"},
    {"event": "something new", "mode": "dry-fiber", "t_s": 1.0, "count": 3, "extra": None, "doc": {"a": 1}},
]


def readable(text: str) -> bool:
    return (re.search(r"\w=\S", text) is None and "None" not in text and "{" not in text and "[" not in text
            and "t_s" not in text and text[:1].isupper() and text.endswith("."))


@pytest.mark.parametrize("doc", EVENTS, ids=lambda d: d["event"] + "-" + str(d.get("action") or d.get("outcome") or ""))
def test_every_cycle_event_reads_as_a_plain_sentence(doc):
    said = sentence(doc)
    assert said is not None
    level, text = said
    assert readable(text), text
    assert level in ("info", "warning", "error")


def test_the_levels_match_what_happened():
    by = {(d["event"], d.get("action") or d.get("outcome")): sentence(d) for d in EVENTS}
    assert by[("decision", "override")][0] == "info"  # an override is the operator's word, not a warning
    assert "N moved by 42 µm" in by[("decision", "override")][1] and "forced" in by[("decision", "override")][1]
    assert by[("verified", "failure")][0] == "error"  # a failure is an error
    assert by[("fault", None)][0] == "error"
    assert by[("failure", None)][0] == "error"
    assert by[("aborted", None)][0] == "warning"
    assert by[("warning", None)][0] == "warning"
    assert by[("verified", "success")][0] == "info"
    assert "(120, -33, -250) µm" in by[("grasp points", None)][1]
    assert sentence({"event": "finished", "outcome": "success", "cause": None}) is None  # the window says it


def test_a_cycles_end_is_one_sentence_at_its_outcomes_level():
    from fibrobot_core.automation.sequence import CycleResult

    assert cycle_summary(3, CycleResult("dry-fiber", "failure", "S did not close", cycle_s=41.25)) == (
        "error", "Cycle 3: failure after 41.2 s: S did not close.")
    assert cycle_summary(4, CycleResult("dry-fiber", "success", None, cycle_s=30.0))[0] == "info"
    assert cycle_summary(5, CycleResult("dry-fiber", "aborted", "Abort pressed"))[0] == "warning"


def test_the_log_stamps_the_time_of_day_and_keeps_a_bounded_number_of_lines(qtbot):
    from fibrobot_gui.widgets import log_panel

    panel = log_panel.LogPanel()
    qtbot.addWidget(panel)
    panel.add("Detected 14 objects.", "info")
    panel.add("The cycle failed: no path.", "error")
    lines = panel.text.toPlainText().splitlines()
    now = dt.datetime.now()
    for line in lines:
        m = LINE.match(line)
        assert m, line
        stamped = now.replace(hour=int(m[1]), minute=int(m[2]), second=int(m[3]))
        assert abs((now - stamped).total_seconds()) < 120  # the time of day, not the rig's clock
    assert [LINE.match(x)[4] for x in lines] == ["info", "error"]
    panel.level.setCurrentText("error")
    assert panel.text.toPlainText().count("\n") == 0 and "failed" in panel.text.toPlainText()
    panel.level.setCurrentText("all")
    for k in range(log_panel.MAX_LINES + 50):
        panel.add(f"Line {k}.")
    assert len(panel.lines) == log_panel.MAX_LINES and panel.text.blockCount() <= log_panel.MAX_LINES
    with pytest.raises(ValueError):
        panel.add("Unknown level.", "debug")


@pytest.mark.slow
def test_a_cycle_in_the_log_reads_as_sentences_with_the_time_of_day(open_window, catch):
    window = open_window(182)
    with catch(window.session.finished, 60000):
        window.controls.auto_button.click()
    lines = window.log.toPlainText().splitlines()
    assert len(lines) > 5
    for line in lines:
        m = LINE.match(line)
        assert m, line
        assert re.search(r"\w=\S", m[5]) is None and "None" not in m[5] and "{'" not in m[5], line
    assert any("Cycle 1: success" in line and " info " in line for line in lines)
    assert any("Detected" in line for line in lines) and any("Grasp points planned" in line for line in lines)
