"""The measurement record: every fiber and bond handled, in SQLite.

SQLite is the embedded default: one file, no server, readable by every
analysis tool.  The file is opened in WAL mode with ``synchronous=FULL``,
and each handled object is written in one transaction, so a crash (even a
``kill -9`` in the middle of a sequence) loses nothing that was committed
and never leaves a half-written row or a corrupt file.

Schema (version 3; ``PRAGMA user_version`` holds it, ``PRAGMA
application_id`` says the file is a Fibrobot record; :data:`MIGRATIONS`
brings older files up to date when a run writes into them, in order, each in
its own transaction; the reading commands read them as they are):

``runs``
    id, started (ISO time), mode, rig, folder
``handled``
    id, run_id, cycle (1, 2, ... within the run), seed (simulated scene or
    NULL), kind (fiber / bond), outcome (success / failure / fault /
    aborted), cause, length_um, width_um, curl, centerline_um (JSON
    [[x, y, z], ...]), grasp_points_um (JSON {gripper: [x, y, z]}, each in
    its gripper's frame), break_force_mN, cycle_s, compute_s, steps (JSON
    [[step, s], ...]), created (ISO time), params_hash (the parameter tree
    the cycle ran with: the run folder's ``params/<hash>.toml``; NULL in rows
    written before version 3), rules (JSON: the chosen target's rules at its
    grasp points as the detection decided them, ``[{"name", "passed",
    "value", "unit", "threshold", "at_least", "slack"}, ...]``, ``slack`` the
    value's distance to the threshold, positive on the passing side; NULL
    before version 3 or without a target), for ``fibrobot record rules``
``overrides``
    id, handled_id, gripper, displacement_um, forced (0/1), warnings (JSON)
``tests`` (version 4)
    id, handled_id, run_id, kind (bond-shear / tensile), sensor, failure_mode,
    strength_role (value / censored / excluded), peak_force_uN,
    stiffness_N_per_m, displacement_at_break_um, work_to_break_nJ, span_um,
    width_um, ended (why the test ended), params (JSON), curve_file (the
    test's HDF5 file, relative to its run folder), metadata (JSON: the
    sample's, as entered for the run), truth (JSON: the simulator's account,
    simulated rig only), excluded (the operator's reason, or NULL), created

Version 4 also stops ``handled.break_force_mN`` from holding what the
simulator drew: it holds a measured bond break force (the test's peak, mN)
or NULL; what older files held there (only the simulated rig ever filled it)
is moved to ``simulated_break_force_mN``.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
import os
import sqlite3
import tempfile
from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import new_file_mode, write_text_atomically

SCHEMA_VERSION = 5

#: ``PRAGMA application_id`` of a Fibrobot record (from version 2): "FbRc"
APPLICATION_ID = 0x46625263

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
    # the file says what it is: SQLite's header field for applications (`file` shows it too)
    2: [f"PRAGMA application_id = {APPLICATION_ID}"],
    # the parameter tree each handled object was decided and moved with (run_params.params_hash)
    # ... and the chosen target's rules with their thresholds and margins (fibrobot record rules)
    3: ["ALTER TABLE handled ADD COLUMN params_hash TEXT", "ALTER TABLE handled ADD COLUMN rules TEXT"],
    # the force tests, and the simulator's drawn break forces moved out of the measured column
    4: [
        """CREATE TABLE tests (id INTEGER PRIMARY KEY, handled_id INTEGER NOT NULL REFERENCES handled(id),
                               run_id INTEGER NOT NULL REFERENCES runs(id), kind TEXT NOT NULL, sensor TEXT,
                               failure_mode TEXT NOT NULL, strength_role TEXT, peak_force_uN REAL,
                               stiffness_N_per_m REAL, displacement_at_break_um REAL, work_to_break_nJ REAL,
                               span_um REAL, width_um REAL, ended TEXT, params TEXT, curve_file TEXT,
                               metadata TEXT, truth TEXT, excluded TEXT, created TEXT NOT NULL)""",
        "CREATE INDEX tests_run ON tests(run_id)",
        "ALTER TABLE handled ADD COLUMN simulated_break_force_mN REAL",
        "UPDATE handled SET simulated_break_force_mN = break_force_mN, break_force_mN = NULL "
        "WHERE break_force_mN IS NOT NULL",
    ],
    # strain and stress at break, bending stiffness; the sensor checks before a session, and the one each
    # test's curve was corrected with
    5: [
        "ALTER TABLE tests ADD COLUMN strain_at_break REAL",
        "ALTER TABLE tests ADD COLUMN stress_MPa REAL",
        "ALTER TABLE tests ADD COLUMN bending_EI_Nm2 REAL",
        "ALTER TABLE tests ADD COLUMN sensor_check TEXT",
        """CREATE TABLE sensor_checks (id INTEGER PRIMARY KEY, run_id INTEGER REFERENCES runs(id),
                                       created TEXT NOT NULL, reference TEXT, document TEXT NOT NULL)""",
    ],
}

TABLES = ("runs", "handled", "overrides")
TEST_COLUMNS = ("kind", "sensor", "failure_mode", "strength_role", "peak_force_uN", "stiffness_N_per_m",
                "displacement_at_break_um", "work_to_break_nJ", "span_um", "width_um", "ended", "strain_at_break",
                "stress_MPa", "bending_EI_Nm2", "sensor_check")

CSV_COLUMNS = ("run_id", "cycle", "seed", "kind", "outcome", "cause", "length_um", "width_um", "curl",
               "break_force_mN", "cycle_s", "compute_s", "overrides", "created", "params_hash")

RECOVERY = ('keep it, and recover what it holds into a new file: sqlite3 {path} ".recover" | sqlite3 '
            "{path}.recovered.sqlite (then give that one)")


class MeasurementRecord:
    """A measurement record, opened to add to it (``read_only=False``: created
    when there is none, an older schema migrated) or to read it (``read_only=True``:
    the file is opened read-only, never changed, whatever its version).

    Either way a file that is not a Fibrobot record (empty, not SQLite, another
    application's database, a newer schema) or that is damaged (``PRAGMA
    quick_check``) is refused with :class:`BadInputError`, before anything is
    read from it or written into it."""

    def __init__(self, path: str | Path, *, read_only: bool = False):
        self.path = Path(path)
        self.read_only = read_only
        if self.path.is_dir():
            raise BadInputError(f"measurement record {self.path} is a folder; give the record's file "
                                "(e.g. runs/record.sqlite)")
        if read_only and not self.path.is_file():
            raise BadInputError(f"no measurement record at {self.path}")
        if not read_only and not self.path.exists():
            self._create()
        try:
            if read_only:
                uri = self.path.resolve().as_uri() + "?mode=ro"
                self.db = sqlite3.connect(uri, uri=True, timeout=10.0, isolation_level=None,
                                          check_same_thread=False)
            else:
                self.db = sqlite3.connect(self.path, timeout=10.0, isolation_level=None,
                                          check_same_thread=False)
        except sqlite3.Error as exc:
            raise BadInputError(f"measurement record {self.path} cannot be opened ({exc})") from exc
        try:
            self._check()
            if not read_only:
                self.db.execute("PRAGMA journal_mode=WAL")
                self.db.execute("PRAGMA synchronous=FULL")
                self._migrate(self.db)
            self.db.execute("PRAGMA foreign_keys=ON")
        except BaseException as exc:
            self.db.close()
            if isinstance(exc, sqlite3.DatabaseError):
                raise BadInputError(f"measurement record {self.path} is damaged ({exc}): "
                                    + RECOVERY.format(path=self.path)) from exc
            raise

    def _create(self) -> None:
        """A new record with the schema, made beside ``path`` and linked into place only if
        there is still none there: a record either exists whole or not at all, and two
        programs starting at once never replace each other's."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=".record-", suffix=".sqlite")
            os.close(fd)
            os.chmod(tmp, new_file_mode())  # as readable as a record SQLite would have made
        except OSError as exc:
            raise BadInputError(f"cannot make the measurement record {self.path}: {exc.strerror or exc}") from exc
        try:
            db = sqlite3.connect(tmp, isolation_level=None)
            try:
                db.execute("PRAGMA journal_mode=WAL")
                self._migrate(db)
            finally:
                db.close()
            try:
                os.link(tmp, self.path)
            except FileExistsError:
                pass  # another program made it meanwhile: that one is used (and checked)
            except OSError:  # a file system without hard links: renamed, unless one appeared meanwhile
                if not self.path.exists():
                    os.replace(tmp, self.path)
        except (OSError, sqlite3.Error) as exc:
            raise BadInputError(f"cannot make the measurement record {self.path}: "
                                f"{getattr(exc, 'strerror', None) or exc}") from exc
        finally:
            for leftover in (tmp, tmp + "-wal", tmp + "-shm"):
                Path(leftover).unlink(missing_ok=True)

    def _check(self) -> None:
        """Refuse what is not a Fibrobot record, or is damaged."""
        where = f"measurement record {self.path}"
        if self.path.stat().st_size == 0:
            raise BadInputError(f"{where} is an empty file, not a Fibrobot record: give the record "
                                "(runs/record.sqlite), or remove the empty file")
        try:
            problems = [row[0] for row in self.db.execute("PRAGMA quick_check")]
        except sqlite3.DatabaseError as exc:
            if "not a database" in str(exc):
                raise BadInputError(f"{where} is not a Fibrobot record (not an SQLite database): give the "
                                    "record (runs/record.sqlite)") from exc
            raise
        if problems != ["ok"]:
            raise BadInputError(f"{where} is damaged ({problems[0]}" + (f", and {len(problems) - 1} more problems"
                                                                          if len(problems) > 1 else "")
                                + "): " + RECOVERY.format(path=self.path))
        version = self.db.execute("PRAGMA user_version").fetchone()[0]
        application = self.db.execute("PRAGMA application_id").fetchone()[0]
        tables = {t for (t,) in self.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        ours = application == APPLICATION_ID or (application == 0 and version == 1)  # version 1 had no id
        if ours and version > SCHEMA_VERSION:
            raise BadInputError(f"{where} has schema version {version}; this Fibrobot knows up to "
                                f"{SCHEMA_VERSION}: use a newer Fibrobot")
        if not ours or not set(TABLES) <= tables:
            what = "an empty SQLite database" if not tables else \
                f"an SQLite database with the tables {', '.join(sorted(tables))}"
            raise BadInputError(f"{where} is not a Fibrobot record ({what}): give the record "
                                "(runs/record.sqlite); nothing was written into it")

    @staticmethod
    def _migrate(db: sqlite3.Connection) -> None:
        version = db.execute("PRAGMA user_version").fetchone()[0]
        for v in range(version + 1, SCHEMA_VERSION + 1):
            db.execute("BEGIN IMMEDIATE")
            try:
                for statement in MIGRATIONS[v]:
                    db.execute(statement)
                db.execute(f"PRAGMA user_version = {v}")
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise

    @property
    def schema_version(self) -> int:
        return self.db.execute("PRAGMA user_version").fetchone()[0]

    def start_run(self, *, mode: str, rig: str | None = None, folder: str | None = None) -> int:
        cur = self.db.execute("INSERT INTO runs (started, mode, rig, folder) VALUES (?, ?, ?, ?)",
                              (_now(), mode, _text(rig), _text(folder)))
        return int(cur.lastrowid)

    def add(self, run_id: int, cycle: int, result, *, seed: int | None = None) -> int:
        """One handled object (a :class:`~fibrobot_core.automation.sequence.CycleResult`), in one transaction."""
        t = result.target or {}
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cur = self.db.execute(
                """INSERT INTO handled (run_id, cycle, seed, kind, outcome, cause, length_um, width_um, curl,
                   centerline_um, grasp_points_um, break_force_mN, cycle_s, compute_s, steps, created,
                   params_hash, rules)
                   VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)""",
                (run_id, cycle, seed, t.get("kind"), result.outcome, _text(result.cause), t.get("length_um"),
                 t.get("width_um"), t.get("curl"), json.dumps(t.get("centerline_um")) if t else None,
                 json.dumps(result.grasp_points_um), result.break_force_mN, result.cycle_s, result.compute_s,
                 json.dumps([[n, round(s, 4)] for n, s in result.steps]), _now(),
                 getattr(result, "params_hash", None),
                 None if getattr(result, "rules", None) is None else json.dumps(result.rules)))
            handled = int(cur.lastrowid)
            for o in result.overrides:
                self.db.execute("INSERT INTO overrides (handled_id, gripper, displacement_um, forced, warnings) "
                                "VALUES (?, ?, ?, ?, ?)", (handled, o["gripper"], float(o["displacement_um"]),
                                                           int(bool(o["forced"])), json.dumps(o["warnings"])))
            test = getattr(result, "test", None)
            if test is not None:
                test["id"] = self._add_test(run_id, handled, test)  # (the operator may exclude it by this id)
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return handled

    def _add_test(self, run_id: int, handled: int, test: dict) -> int:
        cur = self.db.execute(
            f"""INSERT INTO tests (handled_id, run_id, {", ".join(TEST_COLUMNS)}, params, curve_file, metadata, truth,
                excluded, created) VALUES ({", ".join("?" * (len(TEST_COLUMNS) + 8))})""",
            (handled, run_id, *(test.get(c) for c in TEST_COLUMNS), json.dumps(test.get("params")),
             _text(test.get("curve_file")), json.dumps(test.get("metadata")),
             None if test.get("truth") is None else json.dumps(test["truth"]), _text(test.get("excluded")), _now()))
        return int(cur.lastrowid)

    def tests(self, run_id: int | None = None) -> list[dict]:
        """The force tests (JSON columns decoded), oldest first."""
        if "tests" not in self._tables():
            return []  # a record from before version 4, read as it is
        cur = self.db.execute("SELECT * FROM tests" + (" WHERE run_id = ?" if run_id is not None else "")
                              + " ORDER BY id", () if run_id is None else (run_id,))
        names = [d[0] for d in cur.description]
        rows = [dict(zip(names, r)) for r in cur.fetchall()]
        for r in rows:
            for key in ("params", "metadata", "truth"):
                r[key] = None if r[key] is None else json.loads(r[key])
        return rows

    def add_sensor_check(self, run_id: int | None, check: dict) -> int:
        """A sensor check before a session (:class:`~fibrobot_core.calibration.rig_compliance.RigCompliance`'s
        document), with the run it was made for."""
        cur = self.db.execute("INSERT INTO sensor_checks (run_id, created, reference, document) VALUES (?, ?, ?, ?)",
                              (run_id, str(check["created"]), _text(check.get("reference")), json.dumps(check)))
        return int(cur.lastrowid)

    def sensor_checks(self, run_id: int | None = None) -> list[dict]:
        """The sensor checks (their documents), oldest first (none in a record from before version 5)."""
        if "sensor_checks" not in self._tables():
            return []
        cur = self.db.execute("SELECT run_id, document FROM sensor_checks" + (" WHERE run_id = ?" if run_id is not None
                                                                              else "") + " ORDER BY id",
                              () if run_id is None else (run_id,))
        return [{"run_id": r, **json.loads(doc)} for r, doc in cur.fetchall()]

    def exclude_test(self, test_id: int, reason: str) -> None:
        """The operator's exclusion of a test from the statistics, with the reason (kept in the record)."""
        if not reason or not reason.strip():
            raise BadInputError("an excluded test needs a reason (e.g. \"the fiber was damaged before the test\")")
        cur = self.db.execute("UPDATE tests SET excluded = ? WHERE id = ?", (_text(reason.strip()), test_id))
        if cur.rowcount == 0:
            raise BadInputError(f"the record has no test {test_id}")

    def _tables(self) -> set[str]:
        return {t for (t,) in self.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}

    def run_id_of(self, run: str | int) -> int:
        """A run's id from its id (``7``, ``"7"``) or its run folder's name (``20261224T215623_bond``, or a
        path ending in it); a clear error naming the runs held when there is none."""
        text = str(run).strip().rstrip("/")
        if text.isdigit():
            if self.has_run(int(text)):
                return int(text)
            raise BadInputError(f"the record {self.path} holds no run {text} ({self.runs_held()})")
        name = Path(text).name
        rows = self.db.execute("SELECT id, folder FROM runs WHERE folder IS NOT NULL").fetchall()
        found = [i for i, folder in rows if Path(folder).name == name]
        if len(found) == 1:
            return int(found[0])
        raise BadInputError(f"the record {self.path} holds no run folder named {name!r} ({self.runs_held()}; "
                            "give the run's id, or the name of its folder, e.g. 20261224T215623_bond)")

    def has_run(self, run_id: int) -> bool:
        return self.db.execute("SELECT 1 FROM runs WHERE id = ?", (run_id,)).fetchone() is not None

    def runs_held(self) -> str:
        """The runs the record holds, in words: "runs 1 to 7", "no runs"."""
        lo, hi, n = self.db.execute("SELECT MIN(id), MAX(id), COUNT(*) FROM runs").fetchone()
        return "no runs" if not n else f"run {lo}" if n == 1 else f"{n} runs, {lo} to {hi}"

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
            w.writerow([r.get(c) for c in CSV_COLUMNS])  # (an older record read as it is: no params_hash)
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
                "mean_cycle_s": round(float(np.mean([r["cycle_s"] for r in attempted])), 3) if attempted else None,
                "tests": tests_summary(self.tests(run_id))}

    def integrity_ok(self) -> bool:
        return self.db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

    def close(self) -> None:
        self.db.close()


def tests_summary(tests: list[dict]) -> dict:
    """Per test kind: the count, the failure modes, and the distributions of what the tests measured (those the
    operator excluded left out): mean, median and their 95 % bootstrap intervals; the peak force's
    maximum-likelihood Weibull fit with the tests that did not break right-censored."""
    from fibrobot_core.analysis.strength_stats import summary, weibull_fit
    from fibrobot_core.errors import FibrobotError

    out = {}
    for kind in sorted({t["kind"] for t in tests}):
        rows = [t for t in tests if t["kind"] == kind]
        kept = [t for t in rows if not t["excluded"]]
        modes: dict[str, int] = {}
        for t in kept:
            modes[t["failure_mode"]] = modes.get(t["failure_mode"], 0) + 1
        doc = {"tests": len(rows), "excluded": len(rows) - len(kept), "failure_modes": modes}
        strengths = [t for t in kept if t["strength_role"] in ("value", "censored") and t["peak_force_uN"]]
        for key, chosen in (("peak_force_uN", strengths), ("stiffness_N_per_m", kept), ("work_to_break_nJ", kept)):
            values = np.array([t[key] for t in chosen if t[key] is not None], dtype=float)
            if len(values):
                st = summary(values)
                doc[key] = {"n": st.count, "mean": _round(st.mean), "median": _round(st.median),
                            "std": _round(st.std), "mean_ci": _round_all(st.mean_ci),
                            "median_ci": _round_all(st.median_ci)}
        if strengths:
            censored = np.array([t["strength_role"] == "censored" for t in strengths])
            try:
                w = weibull_fit(np.array([t["peak_force_uN"] for t in strengths], dtype=float), censored)
                doc["weibull"] = {"shape": _round(w.shape), "scale_uN": _round(w.scale), "n": w.n,
                                  "n_censored": w.n_censored}
            except FibrobotError as exc:
                doc["weibull"] = {"not_fitted": str(exc)}
        out[kind] = doc
    return out


def _round(v, nd: int = 3):
    return None if v is None else round(float(v), nd)


def _round_all(vs):
    return None if vs is None else [_round(v) for v in vs]


def _text(value: str | None) -> str | None:
    """``value`` as SQLite can hold it (UTF-8): a file name's undecodable bytes (surrogate
    escapes, :func:`os.fsdecode`) written as ``\\xe9``."""
    if value is None:
        return None
    return value.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="milliseconds")
