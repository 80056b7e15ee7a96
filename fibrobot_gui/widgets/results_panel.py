"""The results: a table of the cycles shown (this session's run, or a run folder opened), the
histograms of the handled fibers, and the CSV export of exactly what the table shows.

The table's columns are the CSV's (cycle, kind, outcome, cause, length, width, curl, overrides,
cycle and compute time).  Bounded: a session's run keeps its newest ``MAX_ROWS`` cycles on screen
(the run folder has them all)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
from PySide6.QtWidgets import QTableWidget, QTableWidgetItem

from fibrobot_core.automation.sequence import CycleResult
from fibrobot_core.errors import BadInputError, FibrobotError

MAX_ROWS = 2000
# (header shown, CSV column)
COLUMNS = (("cycle", "cycle"), ("kind", "kind"), ("outcome", "outcome"), ("cause", "cause"),
           ("length µm", "length_um"), ("width µm", "width_um"), ("curl", "curl"), ("overrides", "overrides"),
           ("cycle s", "cycle_s"), ("compute s", "compute_s"), ("params", "params_hash"))


def _fmt(value, digits: int) -> str:
    if value is None:
        return ""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    return "" if not math.isfinite(x) else f"{x:.{digits}f}"


def row_of(number: int, r: CycleResult) -> list[str]:
    """One cycle as the table shows it and the CSV writes it."""
    t = r.target or {}
    return [str(number), t.get("kind") or "", r.outcome, r.cause or "", _fmt(t.get("length_um"), 0),
            _fmt(t.get("width_um"), 1), _fmt(t.get("curl"), 3), str(len(r.overrides or [])),
            _fmt(r.cycle_s, 1), _fmt(r.compute_s, 3), getattr(r, "params_hash", None) or ""]


def read_run(folder) -> tuple[list[tuple[int, CycleResult]], int]:
    """A run folder's cycles (number, result) from its cycles.jsonl, and how many lines were unreadable
    (a line cut short by a crash: the others are whole, one fsync per cycle)."""
    path = Path(folder) / "cycles.jsonl"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise BadInputError(f"{folder} is not a run folder (no readable cycles.jsonl: "
                            f"{exc.strerror or exc})") from exc
    fields = set(CycleResult.__dataclass_fields__)
    rows, bad = [], 0
    for k, line in enumerate(lines):
        try:
            doc = json.loads(line)
            rows.append((int(doc.get("cycle") or k + 1), CycleResult(**{f: v for f, v in doc.items() if f in fields})))
        except (ValueError, TypeError, AttributeError):
            bad += 1
    return rows, bad


def run_tests(folder, rows: list[tuple[int, CycleResult]]) -> list[dict]:
    """The force tests of a run folder's cycles (``rows``, from :func:`read_run`), with their id and the operator's
    exclusion as the measurement record beside the folder (``../record.sqlite``) holds them now: cycles.jsonl is
    written before the record gives a test its id, and an exclusion comes later still.  Without the record, or
    the run in it, the tests as cycles.jsonl has them."""
    tests = [dict(r.test) for _n, r in rows if r.test]
    path = Path(folder).parent / "record.sqlite"
    if not tests or not path.is_file():
        return tests
    from fibrobot_core.automation.record import MeasurementRecord

    try:
        record = MeasurementRecord(path, read_only=True)
    except FibrobotError:
        return tests
    try:
        recorded = {t["curve_file"]: t for t in record.tests(record.run_id_of(Path(folder).name)) if t["curve_file"]}
    except FibrobotError:
        recorded = {}
    finally:
        record.close()
    for t in tests:
        found = recorded.get(t.get("curve_file"))
        if found is not None:
            t["id"], t["excluded"] = found["id"], found["excluded"]
    return tests


class ResultsPanel(QTableWidget):
    def __init__(self, parent=None):
        super().__init__(0, len(COLUMNS), parent)
        self.setHorizontalHeaderLabels([h for h, _ in COLUMNS])
        self.horizontalHeader().setStretchLastSection(True)
        self.verticalHeader().setVisible(False)
        import pyqtgraph as pg

        self.histograms = pg.GraphicsLayoutWidget()
        self.hist_plots = {}
        for k, (key, label) in enumerate((("length_um", "length (µm)"), ("width_um", "width (µm)"),
                                          ("curl", "curl"))):
            self.hist_plots[key] = self.histograms.addPlot(row=0, col=k, title=f"handled fibers: {label}")
        self.shown: list[tuple[int, CycleResult]] = []  # what the table shows, in order

    def show_rows(self, rows: list[tuple[int, CycleResult]]) -> None:
        self.shown = list(rows)[-MAX_ROWS:]
        self.setRowCount(0)
        for number, r in self.shown:
            self._append(number, r)
        self._update_histograms()

    def add(self, number: int, result: CycleResult) -> None:
        self.shown.append((number, result))
        self._append(number, result)
        if len(self.shown) > MAX_ROWS:
            del self.shown[0]
            self.removeRow(0)
        self._update_histograms()

    def _append(self, number: int, result: CycleResult) -> None:
        row = self.rowCount()
        self.insertRow(row)
        for col, text in enumerate(row_of(number, result)):
            item = QTableWidgetItem(text)
            if text:
                item.setToolTip(text)  # a long cause in full
            self.setItem(row, col, item)

    def export_csv(self, path) -> int:
        """The rows shown written to ``path`` (the table's columns); returns how many."""
        import io

        from fibrobot_core.files import write_text_atomically

        text = io.StringIO(newline="")
        w = csv.writer(text)
        w.writerow([c for _, c in COLUMNS])
        for number, r in self.shown:
            t = r.target or {}
            w.writerow([number, t.get("kind") or "", r.outcome, r.cause or "", t.get("length_um", ""),
                        t.get("width_um", ""), "" if t.get("curl") is None else t["curl"],
                        len(r.overrides or []), round(r.cycle_s, 3), round(r.compute_s, 4),
                        getattr(r, "params_hash", None) or ""])
        write_text_atomically(path, text.getvalue())  # (through the one atomic writer: never half a file)
        return len(self.shown)

    def _update_histograms(self) -> None:
        import pyqtgraph as pg

        done = [r.target for _n, r in self.shown if r.outcome == "success" and r.target]
        for key, plot in self.hist_plots.items():
            values = np.array([t[key] for t in done if t.get(key) is not None], dtype=float)
            plot.clear()
            if len(values):
                counts, edges = np.histogram(values, bins=min(12, max(1, len(values))))
                plot.addItem(pg.BarGraphItem(x0=edges[:-1], x1=edges[1:], height=counts, brush=(80, 160, 230)))
