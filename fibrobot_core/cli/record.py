"""``fibrobot record`` (the measurement record: summary, CSV export, outcomes against the rules'
margins) and
``fibrobot replay`` (a run's decisions made again from its folder).

Both only read: the record is opened read-only (a file that is not a
Fibrobot record, or is damaged, is refused and left as it was), and an
older record's schema is read as it is.

replay exits 0 when every decision came out the same, 1 when one differs or
the run holds nothing to replay (no detection frames), 2 for a folder that
is not a run folder.
"""

from __future__ import annotations

import sys

from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_folder import replay_run
from fibrobot_core.cli.common import Exit, check_output_file, fail
from fibrobot_core.cli.params import params_from_args
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text, write_text_atomically


def run_record(args) -> int:
    if args.action == "export" and not args.csv:
        return fail("record export needs --csv OUT (the CSV file to write)")
    if args.action == "summary" and args.csv:
        return fail("--csv goes with record export or record rules")
    if getattr(args, "json", None) and args.action == "export":
        return fail("--json goes with record summary or record rules")
    if getattr(args, "tests", None) and args.action != "export":
        return fail("--tests DIR goes with record export")
    for option, path in (("--csv", args.csv), ("--json", getattr(args, "json", None))):
        problem = check_output_file(path, option)
        if problem:
            return fail(problem)
    try:
        record = MeasurementRecord(args.database, read_only=True)
    except FibrobotError as exc:
        return fail(exc)
    try:
        if args.run is not None:
            try:
                args.run = record.run_id_of(args.run)
            except FibrobotError as exc:
                return fail(exc)
        if args.action == "export":
            try:
                n = record.export_csv(args.csv, run_id=args.run)
                print(f"{n} rows written to {args.csv}", file=sys.stderr)
                if getattr(args, "tests", None):
                    tests, curves, missing = export_tests(record, args.tests, run_id=args.run)
                    lost = f"; {len(missing)} curve files not found ({', '.join(missing[:2])})" if missing else ""
                    print(f"{tests} tests written to {args.tests}/tests.csv, {curves} curves to {args.tests}/curves"
                          + lost, file=sys.stderr)
            except OSError as exc:
                return fail(f"cannot write the export: {exc.strerror or exc}")
        elif args.action == "rules":
            return _rules(record, args)
        else:
            doc = record.summary(run_id=args.run)
            print("\n".join(summary_lines(doc, args.database, args.run)))
            if args.json:
                try:
                    write_text_atomically(args.json, json_text(doc, indent=1) + "\n")
                except OSError as exc:
                    return fail(f"cannot write --json {args.json}: {exc.strerror or exc}")
    finally:
        record.close()
    return Exit.DONE


def summary_lines(doc: dict, database, run_id) -> list[str]:
    """``record summary`` for a person: the cycles, their failures, the objects' sizes, the force tests."""
    where = f"run {run_id}" if run_id is not None else "all runs"
    lines = [f"{database}, {where}: {doc['handled']} handled, {doc['attempted']} attempted, {doc['successes']} "
             f"succeeded" + (f" ({100 * doc['success_rate']:.0f} %)" if doc["success_rate"] is not None else "")
             + (f", mean cycle {doc['mean_cycle_s']:.1f} s" if doc["mean_cycle_s"] is not None else "")]
    for cause, n in sorted(doc["failures"].items(), key=lambda kv: -kv[1]):
        lines.append(f"  failed {n} x: {cause}")
    for key, label in (("length_um", "length µm"), ("width_um", "width µm"), ("curl", "curl")):
        d = doc.get(key)
        if d:
            lines.append(f"  {label:<10} n {d['n']}, mean {d['mean']:g}, median {d['median']:g}, "
                         f"10-90 % {d['p10']:g} .. {d['p90']:g}")
    for kind, t in (doc.get("tests") or {}).items():
        modes = ", ".join(f"{m} {n}" for m, n in sorted(t["failure_modes"].items(), key=lambda kv: -kv[1]))
        lines.append(f"{kind} tests: {t['tests']}" + (f" ({t['excluded']} excluded by the operator)" if t["excluded"]
                                                      else "") + (f"; {modes}" if modes else ""))
        for key, label in (("peak_force_uN", "peak force µN"), ("stiffness_N_per_m", "stiffness N/m"),
                           ("work_to_break_nJ", "work nJ")):
            d = t.get(key)
            if d:
                ci = d["mean_ci"]
                lines.append(f"  {label:<14} n {d['n']}, mean {d['mean']:g}"
                             + (f" (95 % CI {ci[0]:g} .. {ci[1]:g})" if ci else "") + f", median {d['median']:g}")
        w = t.get("weibull")
        if w and "shape" in w:
            lines.append(f"  Weibull        shape {w['shape']:g}, scale {w['scale_uN']:g} µN (n {w['n']}, "
                         f"{w['n_censored']} censored: held without breaking)")
        elif w:
            lines.append(f"  Weibull        not fitted: {w['not_fitted']}")
    return lines


TEST_CSV_COLUMNS = ("id", "run_id", "handled_id", "kind", "sensor", "failure_mode", "strength_role", "peak_force_uN",
                    "stiffness_N_per_m", "displacement_at_break_um", "work_to_break_nJ", "span_um", "width_um",
                    "ended", "excluded", "curve_file", "created")


def export_tests(record, folder, run_id=None) -> tuple[int, int, list[str]]:
    """The tests as ``folder/tests.csv`` and each test's curve as ``folder/curves/<run>_<cycle>_<kind>.csv``
    (read from its run folder's HDF5 file); returns (tests, curves written, curve files not found)."""
    import csv
    import io
    from pathlib import Path

    from fibrobot_core.automation.test_curves import export_curve_csv

    out = Path(folder)
    tests = record.tests(run_id)
    folders = dict(record.db.execute("SELECT id, folder FROM runs").fetchall())
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow((*TEST_CSV_COLUMNS, "params", "metadata"))
    for t in tests:
        w.writerow([t.get(c) for c in TEST_CSV_COLUMNS] + [json_text(t["params"]), json_text(t["metadata"])])
    (out / "curves").mkdir(parents=True, exist_ok=True)
    write_text_atomically(out / "tests.csv", buf.getvalue())
    written, missing = 0, []
    for t in tests:
        if not t["curve_file"] or not folders.get(t["run_id"]):
            continue
        source = Path(folders[t["run_id"]]) / t["curve_file"]
        if not source.is_file():
            missing.append(str(source))
            continue
        export_curve_csv(source, out / "curves" / f"{t['run_id']}_{Path(t['curve_file']).stem}.csv")
        written += 1
    return len(tests), written, missing


def run_replay(args) -> int:
    try:
        tree = params_from_args(args) if (args.preset or args.params) else None  # (None: each cycle's own)
        rows = replay_run(args.folder, tree)
    except FibrobotError as exc:
        return fail(exc)
    if not rows:
        return fail(f"nothing to replay: run folder {args.folder} holds no detection frames of any cycle "
                    "(the run ended before its first detection)", Exit.NOT_MET)
    same = 0
    for r in rows:
        agree = r["logged"] is not None and tuple(r["logged"]) == tuple(r["replayed"])
        same += agree
        print(f"cycle {r['cycle']}: logged {r['logged']} (objects, graspable), replayed {r['replayed']}, chosen "
              f"{r['chosen']} graspable again: {r['chosen_graspable_again']}{'' if agree else '  DIFFERS'}")
    print(f"{same} of {len(rows)} decisions replayed the same", file=sys.stderr)
    return Exit.DONE if same == len(rows) else Exit.NOT_MET


RULES_CSV_COLUMNS = ("rule", "unit", "at_least", "threshold", "slack_low", "slack_high", "cycles", "successes",
                     "success_rate", "suggested_threshold", "failures_excluded", "successes_excluded")


def _rules(record, args) -> int:
    """``record rules``: success per rule-margin bin, and each rule's threshold the outcomes point to."""
    import csv
    import io

    from fibrobot_core.analysis.rule_outcomes import report_lines, rule_outcomes
    from fibrobot_core.files import write_text_atomically

    if record.schema_version < 3:
        return fail(f"the record {args.database} has schema version {record.schema_version}: its cycles carry no "
                    "rule margins (recorded from Fibrobot's record schema 3 on); record new cycles", Exit.NOT_MET)
    advice = rule_outcomes(record.rows(args.run), bins=args.bins)
    if not advice:
        return fail(f"no cycle in {args.database}" + (f" run {args.run}" if args.run is not None else "")
                    + " succeeded or failed with its rules recorded: nothing to analyse", Exit.NOT_MET)
    print("\n".join(report_lines(advice)))
    try:
        if args.csv:
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(RULES_CSV_COLUMNS)
            for a in advice:
                d = a.to_dict()
                for b in d["bins"]:
                    w.writerow([d["rule"], d["unit"], d["at_least"], d["threshold"], b["slack_low"], b["slack_high"],
                                b["cycles"], b["successes"], b["success_rate"], d["suggested_threshold"],
                                d["failures_excluded"], d["successes_excluded"]])
            write_text_atomically(args.csv, buf.getvalue())
        if args.json:
            write_text_atomically(args.json, json_text({"schema_version": 1, "database": str(args.database),
                                                        "run": args.run, "rules": [a.to_dict() for a in advice]},
                                                       indent=1) + "\n")
    except OSError as exc:
        return fail(f"cannot write the analysis: {exc.strerror or exc}")
    return Exit.DONE
