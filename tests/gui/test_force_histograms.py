"""The Histograms tab's force tests (issue 17): fed by the session's ``test_done`` and ``test_excluded`` as the
Tests tab is, per kind and quantity, with the units in the axis label; the tests that do not count for a
strength left out and said, the censored ones drawn apart; an opened run folder's tests shown until the next
cycle."""

from __future__ import annotations

import json

import pyqtgraph as pg

from fibrobot_core.automation.sequence import CycleResult


def _test(test_id, kind="tensile", peak_uN=8000.0, role="value", mode="fiber broke", **more) -> dict:
    broke = role == "value"
    return {"id": test_id, "kind": kind, "peak_force_uN": peak_uN, "strength_role": role, "failure_mode": mode,
            "excluded": None, "stiffness_N_per_m": peak_uN / 40.0, "work_to_break_nJ": peak_uN * 0.02 if broke
            else None, "displacement_at_break_um": peak_uN / 30.0 if broke else None, "samples": 900, **more}


def _bars(tab) -> list[dict]:
    """The plot's bars: x0, x1, y0 and height of each bar item, as drawn."""
    return [{k: list(item.opts[k]) if item.opts.get(k) is not None else None for k in ("x0", "x1", "y0", "height")}
            for item in tab.plot.getPlotItem().items if isinstance(item, pg.BarGraphItem)]


def _axis(tab, name: str) -> str:
    return tab.plot.getAxis(name).label.toPlainText().strip()


def _done(window, *tests) -> None:
    for t in tests:
        window.session.test_done.emit(t, "success", None)  # (the session emits it so after each test)


def test_the_sessions_tests_are_counted_per_kind_and_an_exclusion_leaves_its_test_out(idle_window):
    w, tab = idle_window, idle_window.histograms
    assert w.results_tabs.indexOf(tab) >= 0 and w.results_tabs.tabText(w.results_tabs.indexOf(tab)) == "Histograms"
    assert tab.kind is None and tab.stack.currentIndex() == 0  # the handled fibers' histograms first
    _done(w, *[_test(k, peak_uN=p) for k, p in enumerate((5000.0, 6000.0, 7000.0, 7500.0), start=1)],
          _test(5, peak_uN=11000.0, role="censored", mode="nothing broke within the limit"),
          _test(6, peak_uN=2500.0, role="excluded", mode="fiber broke at the jaw"),
          _test(7, "bond-shear", 700.0, mode="bond broke"), _test(8, "bond-shear", 900.0, mode="bond broke"))
    w.session.test_done.emit(None, "refused", "the rig is not open yet")  # no test: nothing added
    items = [tab.what.itemText(i) for i in range(tab.what.count())]
    assert items == ["handled fibers", "bond-shear tests (2)", "tensile tests (6)", "bending tests"]
    tab.choose("tensile", "peak_force_uN")
    assert tab.stack.currentIndex() == 1 and tab.quantity.isVisibleTo(tab)
    assert _axis(tab, "bottom") == "peak force (mN)" and _axis(tab, "left") == "tests"
    h = tab.shown
    assert (h.n_counted, h.n_censored, h.left_out) == (4, 1, {"broke at the jaw": 1})
    counted, censored = _bars(tab)  # the censored test stacked on the breaks, in its own item
    assert sum(counted["height"]) == 4 and sum(censored["height"]) == 1 and censored["y0"] == counted["height"]
    assert counted["x0"][0] == 5.0 and counted["x1"][-1] == 11.0  # mN
    said = tab.note.toolTip()  # (the line over the plot: all of it, or its short form in a narrow dock)
    assert "4 broke; 1 did not break (orange); left out: 1 broke at the jaw" in said and "lower bound" in said

    w.session.test_excluded.emit(3, "the fiber was cut by S's jaw")  # the operator's, by the test's id
    assert tab.shown.n_counted == 3 and tab.shown.left_out == {"broke at the jaw": 1, "by the operator": 1}
    assert "left out: 1 broke at the jaw, 1 by the operator" in tab.note.toolTip()
    assert w.force_tests.table.rowCount() == 8  # the Tests tab fed by the same signal

    tab.choose("tensile", "stiffness_N_per_m")  # the jaw break's loading line counts; the exclusion does not
    assert _axis(tab, "bottom") == "stiffness (N/m)" and tab.shown.n_counted == 5
    tab.choose("bond-shear")  # the quantity chosen kept where the kind has it
    assert tab.quantity.currentData() == "stiffness_N_per_m" and tab.shown.n_counted == 2 and len(_bars(tab)) == 1


def test_bending_offers_its_stiffness_ei_and_a_kind_without_tests_says_so(idle_window):
    w, tab = idle_window, idle_window.histograms
    tab.choose("bending")
    assert tab.note.text() == "no bending test yet" and _bars(tab) == []
    _done(w, *[_test(k, "bending", 60.0, role="excluded", mode="nothing broke within the limit",
                     bending_EI_Nm2=ei) for k, ei in enumerate((5.2e-13, 6.1e-13, 7.3e-13))])
    offered = [tab.quantity.itemData(i) for i in range(tab.quantity.count())]
    assert offered == ["bending_EI_Nm2", "stiffness_N_per_m", "peak_force_uN"]
    assert _axis(tab, "bottom") == "bending stiffness EI (10⁻¹² N·m²)" and tab.shown.n_counted == 3
    tab.choose("tensile")  # no EI there: its first quantity
    assert tab.quantity.currentData() == "peak_force_uN"


def test_an_opened_run_folders_tests_are_shown_until_the_next_cycle(idle_window, tmp_path):
    w, tab = idle_window, idle_window.histograms
    _done(w, _test(1, peak_uN=6000.0))
    folder = tmp_path / "20261217T070000_dry-fiber"
    folder.mkdir()
    cycles = [CycleResult("dry-fiber", "success", None, test=_test(None, peak_uN=p)) for p in (4000.0, 5000.0)]
    cycles.append(CycleResult("dry-fiber", "failure", "S did not close"))  # no test
    with (folder / "cycles.jsonl").open("w", encoding="utf-8") as f:
        for k, r in enumerate(cycles):
            f.write(json.dumps({"cycle": k + 1, "seed": None, **r.to_dict()}) + "\n")
    tab.choose("tensile", "peak_force_uN")
    w.open_run(str(folder))
    assert tab.shown.n_counted == 2 and tab.what.currentText() == "tensile tests (2)"
    w._finished(CycleResult("dry-fiber", "success", None))  # this session's again, as the table
    assert tab.shown.n_counted == 1 and tab.what.currentText() == "tensile tests (1)"


def test_the_line_over_the_plot_is_whole_when_it_fits_in_two_lines_else_short(qtbot):
    from fibrobot_gui.widgets.force_histograms import HistogramsTab

    tab = HistogramsTab(pg.GraphicsLayoutWidget())
    qtbot.addWidget(tab)
    for k, (peak, role, mode) in enumerate(((5000.0, "value", "fiber broke"), (6000.0, "value", "fiber broke"),
                                            (9000.0, "censored", "jaw slipped"),
                                            (3000.0, "excluded", "fiber broke at the jaw"))):
        tab.add_test(_test(k, peak_uN=peak, role=role, mode=mode))
    tab.add_test(_test(9, excluded="cut by a jaw"))
    tab.choose("tensile")
    tab.show()
    tab.resize(600, 230)
    qtbot.waitUntil(lambda: tab.note.width() > 500)
    whole = "2 broke; 1 did not break (orange); left out: 1 broke at the jaw, 1 by the operator"
    assert tab.note.text() == whole
    tab.resize(130, 230)
    qtbot.waitUntil(lambda: tab.note.width() < 140)
    assert tab.note.text() == "2 broke, 1 did not (orange); 2 left out" and whole in tab.note.toolTip()
    assert tab.plot.height() >= 100  # the plot keeps the room


def test_an_opened_run_folders_tests_excluded_later_in_the_record_are_left_out(idle_window, tmp_path):
    """cycles.jsonl is written before the record gives each test its id; the operator's exclusion is in the
    record only: opening the folder reads it from the record beside it."""
    from fibrobot_core.automation.record import MeasurementRecord

    w, tab = idle_window, idle_window.histograms
    folder = tmp_path / "runs" / "20261224T215623_dry-fiber"
    folder.mkdir(parents=True)
    cycles = [CycleResult("dry-fiber", "success", None, test=_test(None, peak_uN=p, curve_file=f"tests/c{k:04d}"
                                                                   "_tensile.h5"))
              for k, p in enumerate((4000.0, 5000.0, 6000.0), start=1)]
    with (folder / "cycles.jsonl").open("w", encoding="utf-8") as f:  # (as the run folder writes it: first)
        for k, r in enumerate(cycles, start=1):
            f.write(json.dumps({"cycle": k, "seed": None, **r.to_dict()}) + "\n")
    record = MeasurementRecord(tmp_path / "runs" / "record.sqlite")
    run_id = record.start_run(mode="dry-fiber", folder=str(folder))
    for k, r in enumerate(cycles, start=1):
        record.add(run_id, k, r)
    record.exclude_test(cycles[1].test["id"], "the fiber was kinked before the test")
    record.close()
    tab.choose("tensile", "peak_force_uN")
    w.open_run(str(folder))
    assert tab.shown.n_counted == 2 and tab.shown.left_out == {"by the operator": 1}
    assert sorted(t["id"] for t in tab.opened) == [c.test["id"] for c in cycles]
