"""The Tests tab: a bond-shear test from the window on the simulated rig, its curve drawn live as the test
samples it, its row in the table; a test of another mode's kind is refused in words."""

from __future__ import annotations

import pytest

HANG_MS = 120_000


def test_a_bond_shear_test_runs_from_the_tests_tab_and_draws_its_curve_live(open_window, qtbot):
    window = open_window(101, mode="bond")
    panel = window.force_tests
    assert panel.kind.currentText() == "bond-shear"  # the kind the rig's mode runs, offered first
    assert "speed" in " ".join(panel.editors)  # the protocol's own parameters, editable
    panel.sample["pulp"].setText("softwood kraft")
    batches = []
    window.session.test_samples.connect(lambda d, f: batches.append(len(f)))
    window.results_tabs.setCurrentWidget(panel)
    panel.start_button.click()
    assert not panel.start_button.isEnabled() and panel.abort_button.isEnabled()
    qtbot.waitUntil(lambda: panel.start_button.isEnabled(), timeout=HANG_MS)
    assert panel.table.rowCount() == 1, panel.message.text()
    test = panel.results[0]
    assert test["failure_mode"] == "bond broke" and test["metadata"] == {"pulp": "softwood kraft",
                                                                          "humidity_percent": 50.0,
                                                                          "temperature_C": 23.0}
    assert len(batches) >= 3  # the samples came while the test ran, not only at its end
    x, y = panel.curve.getData()
    y = y * 1e6  # (plotted in N: the axis takes its prefix)
    assert len(y) == sum(batches) and max(y) >= 0.95 * test["peak_force_uN"]
    assert "bond broke" in panel.message.text()
    hist = window.histograms  # the Histograms tab counts it, a strength in mN
    hist.choose("bond-shear", "peak_force_uN")
    assert hist.shown.n_counted == 1 and hist.shown.edges[0] < test["peak_force_uN"] / 1000 < hist.shown.edges[-1]


def test_a_test_the_mode_cannot_run_is_refused_in_words(open_window, qtbot):
    window = open_window(3)  # dry-fiber
    panel = window.force_tests
    assert panel.kind.currentText() == "tensile"
    panel.kind.setCurrentText("bond-shear")
    panel.start_button.click()
    qtbot.waitUntil(lambda: panel.start_button.isEnabled(), timeout=HANG_MS)
    assert "runs in the bond mode" in panel.message.text() and panel.table.rowCount() == 0


def test_the_operator_excludes_a_test_with_a_reason_kept_in_the_record(open_window, qtbot):
    window = open_window(101, mode="bond")
    panel = window.force_tests
    panel.start_button.click()
    qtbot.waitUntil(lambda: panel.start_button.isEnabled(), timeout=HANG_MS)
    assert panel.table.rowCount() == 1, panel.message.text()
    assert not panel.exclude_button.isEnabled()  # nothing selected
    panel.table.selectRow(0)
    assert panel.exclude_button.isEnabled()
    panel.ask_reason = lambda parent, test: "the secondary was cut by W's jaw"
    panel.exclude_button.click()
    qtbot.waitUntil(lambda: bool(panel.results[0].get("excluded")), timeout=HANG_MS)
    assert panel.table.item(0, panel.table.columnCount() - 1).text() == "the secondary was cut by W's jaw"
    (row,) = window.session.station.run.record.tests()
    assert row["excluded"] == "the secondary was cut by W's jaw"
    hist = window.histograms  # left out of the histograms too, and said
    hist.choose("bond-shear", "peak_force_uN")
    assert hist.shown.n_counted == 0 and hist.shown.left_out == {"by the operator": 1}


def test_the_sensor_check_runs_from_the_tests_tab_and_the_next_test_is_corrected_with_it(open_window, qtbot):
    window = open_window(101, mode="bond")
    panel = window.force_tests
    assert "not checked" in panel.check_status.text()
    panel.check_button.click()
    assert not panel.check_button.isEnabled() and not panel.start_button.isEnabled()  # one thing at a time
    qtbot.waitUntil(lambda: panel.check_button.isEnabled(), timeout=HANG_MS)
    status = panel.check_status.text()
    assert "W 0.7" in status and "N 0.2" in status and "sensor ×" in status, (status, panel.message.text())
    (checked,) = window.session.station.run.record.sensor_checks()  # recorded with the run
    assert {g["gripper"] for g in checked["grippers"]} == {"N", "S", "W"}
    panel.start_button.click()
    qtbot.waitUntil(lambda: panel.start_button.isEnabled(), timeout=HANG_MS)
    assert panel.results[0]["sensor_check"] == checked["created"], panel.message.text()


def test_a_bending_test_runs_from_the_tests_tab_with_w_calibrated(open_window, qtbot):
    window = open_window(3)  # dry-fiber; the calibration store has W's too (the bond mode's)
    panel = window.force_tests
    panel.kind.setCurrentText("bending")
    panel.start_button.click()
    qtbot.waitUntil(lambda: panel.start_button.isEnabled(), timeout=HANG_MS)
    assert panel.table.rowCount() == 1, panel.message.text()
    test = panel.results[0]
    assert test["kind"] == "bending" and test["failure_mode"] == "nothing broke within the limit", test.get("why")
    assert test["bending_EI_Nm2"] == pytest.approx(test["truth"]["bending_EI_Nm2"], rel=0.2)
