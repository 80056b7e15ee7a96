"""The measurement record: every fiber and bond handled, in SQLite.

SQLite is the embedded default: one file, no server, readable by every
analysis tool.  The file is opened in WAL mode with ``synchronous=FULL``,
and each handled object is written in one transaction, so a crash (even a
``kill -9`` in the middle of a sequence) loses nothing that was committed
and never leaves a half-written row or a corrupt file.

Schema (version 1; ``PRAGMA user_version`` holds it; :data:`MIGRATIONS`
brings older files up to date, in order, each in its own transaction):

``runs``
    id, started (ISO time), mode, rig, folder
``handled``
    id, run_id, cycle (1, 2, ... within the run), seed (simulated scene or
    NULL), kind (fiber / bond), outcome (success / failure / fault /
    aborted), cause, length_um, width_um, curl, centerline_um (JSON
    [[x, y, z], ...]), grasp_points_um (JSON {gripper: [x, y, z]}, each in
    its gripper's frame), break_force_mN, cycle_s, compute_s, steps (JSON
    [[step, s], ...]), created (ISO time)
``overrides``
    id, handled_id, gripper, displacement_um, forced (0/1), warnings (JSON)
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
import sqlite3
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import write_text_atomically

SCHEMA_VERSION = 1

MIGRATIONS = {
    1: [
        """CREATE TABLE runs (id INTEGER PRIMARY KEY, started TEXT NOT NULL, mode TEXT NOT NULL,
                              rig TEXT, folder TEXT)""",
        """CREATE TABLE handled (id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id),
                                 cycle INTEGER NOT NULL, seed INTEGER, kind TEXT, outcome TEXT NOT NULL,
                                 cause TEXT, length_um REAL, width_um REAL, curl REAL, centerline_um TEXT,
                                 grasp_points_um TEXT, break_force_mN REAL, cycle_s REAL, compute_s REAL,
                                 steps TEXT, created TEXT NOT NULL)""",
        """CREATE TABLE overrides (id INTEGER PRIMARY KEY, handled_id INTEGER NOT NULL REFERENCES handled(id),
                                   gripper TEXT NOT NULL, displacement_um REAL NOT NULL, forced INTEGER NOT NULL,
                                   warnings TEXT)""",
        "CREATE INDEX handled_run ON handled(run_id)",
    ],
}

CSV_COLUMNS = ("run_id", "cycle", "seed", "kind", "outcome", "cause", "length_um", "width_um", "curl",
               "break_force_mN", "cycle_s", "compute_s", "overrides", "created")


class MeasurementRecord:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.db = sqlite3.connect(str(self.path), timeout=10.0, isolation_level=None,
                                      check_same_thread=False)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.execute("PRAGMA foreign_keys=ON")
            self._migrate()
        except sqlite3.DatabaseError as exc:
            raise BadInputError(f"measurement record {self.path} cannot be opened ({exc}): it is not a Fibrobot "
                                "record, or it is damaged; keep it and start a new one") from exc

    def _migrate(self) -> None:
        version = self.db.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            raise BadInputError(f"measurement record {self.path} has schema version {version}; this Fibrobot "
                                f"knows up to {SCHEMA_VERSION}: use a newer Fibrobot")
        for v in range(version + 1, SCHEMA_VERSION + 1):
            self.db.execute("BEGIN IMMEDIATE")
            try:
                for statement in MIGRATIONS[v]:
                    self.db.execute(statement)
                self.db.execute(f"PRAGMA user_version = {v}")
                self.db.execute("COMMIT")
            except BaseException:
                self.db.execute("ROLLBACK")
                raise

    @property
    def schema_version(self) -> int:
        return self.db.execute("PRAGMA user_version").fetchone()[0]

    def start_run(self, *, mode: str, rig: str | None = None, folder: str | None = None) -> int:
        cur = self.db.execute("INSERT INTO runs (started, mode, rig, folder) VALUES (?, ?, ?, ?)",
                              (_now(), mode, rig, folder))
        return int(cur.lastrowid)

    def add(self, run_id: int, cycle: int, result, *, seed: int | None = None) -> int:
        """One handled object (a :class:`~fibrobot_core.automation.sequence.CycleResult`), in one transaction."""
        t = result.target or {}
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cur = self.db.execute(
                """INSERT INTO handled (run_id, cycle, seed, kind, outcome, cause, length_um, width_um, curl,
                   centerline_um, grasp_points_um, break_force_mN, cycle_s, compute_s, steps, created)
                   VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)""",
                (run_id, cycle, seed, t.get("kind"), result.outcome, result.cause, t.get("length_um"),
                 t.get("width_um"), t.get("curl"), json.dumps(t.get("centerline_um")) if t else None,
                 json.dumps(result.grasp_points_um), result.break_force_mN, result.cycle_s, result.compute_s,
                 json.dumps([[n, round(s, 4)] for n, s in result.steps]), _now()))
            handled = int(cur.lastrowid)
            for o in result.overrides:
                self.db.execute("INSERT INTO overrides (handled_id, gripper, displacement_um, forced, warnings) "
                                "VALUES (?, ?, ?, ?, ?)", (handled, o["gripper"], float(o["displacement_um"]),
                                                           int(bool(o["forced"])), json.dumps(o["warnings"])))
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return handled

    def rows(self, run_id: int | None = None) -> list[dict]:
        q = ("SELECT h.*, (SELECT COUNT(*) FROM overrides o WHERE o.handled_id = h.id) AS overrides "
             "FROM handled h" + (" WHERE run_id = ?" if run_id is not None else "") + " ORDER BY h.id")
        cur = self.db.execute(q, () if run_id is None else (run_id,))
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def export_csv(self, path: str | Path, run_id: int | None = None) -> int:
        """One line per handled object (geometry, outcome, timings); returns the count."""
        rows = self.rows(run_id)
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            w.writerow([r[c] for c in CSV_COLUMNS])
        write_text_atomically(Path(path), buf.getvalue())
        return len(rows)

    def summary(self, run_id: int | None = None) -> dict:
        """Counts, success rate, causes, and the distribution of lengths, widths and curl."""
        rows = self.rows(run_id)
        attempted = [r for r in rows if r["outcome"] in ("success", "failure", "fault", "aborted")]
        success = [r for r in attempted if r["outcome"] == "success"]
        causes: dict[str, int] = {}
        for r in attempted:
            if r["outcome"] != "success":
                key = (r["cause"] or r["outcome"]).split(" (")[0][:80]
                causes[key] = causes.get(key, 0) + 1

        def dist(name: str) -> dict | None:
            v = np.array([r[name] for r in success if r[name] is not None], dtype=float)
            if not len(v):
                return None
            counts, edges = np.histogram(v, bins=min(10, max(1, len(v))))
            return {"n": int(len(v)), "mean": round(float(v.mean()), 3), "median": round(float(np.median(v)), 3),
                    "p10": round(float(np.percentile(v, 10)), 3), "p90": round(float(np.percentile(v, 90)), 3),
                    "histogram": {"edges": np.round(edges, 3).tolist(), "counts": counts.tolist()}}

        forces = [r["break_force_mN"] for r in success if r["break_force_mN"] is not None]
        return {"handled": len(rows), "attempted": len(attempted), "successes": len(success),
                "success_rate": round(len(success) / len(attempted), 4) if attempted else None,
                "failures": causes, "length_um": dist("length_um"), "width_um": dist("width_um"),
                "curl": dist("curl"),
                "break_force_mN": None if not forces else {"n": len(forces),
                                                          "mean": round(float(np.mean(forces)), 3)},
                "mean_cycle_s": round(float(np.mean([r["cycle_s"] for r in attempted])), 3) if attempted else None}

    def integrity_ok(self) -> bool:
        return self.db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

    def close(self) -> None:
        self.db.close()


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="milliseconds")
