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
from fibrobot_core.files import json_text


def run_record(args) -> int:
    if args.action == "export" and not args.csv:
        return fail("record export needs --csv OUT (the CSV file to write)")
    if args.action == "summary" and args.csv:
        return fail("--csv goes with record export or record rules")
    if getattr(args, "json", None) and args.action != "rules":
        return fail("--json goes with record rules (record summary prints JSON)")
    for option, path in (("--csv", args.csv), ("--json", getattr(args, "json", None))):
        problem = check_output_file(path, option)
        if problem:
            return fail(problem)
    try:
        record = MeasurementRecord(args.database, read_only=True)
    except FibrobotError as exc:
        return fail(exc)
    try:
        if args.run is not None and not record.has_run(args.run):
            return fail(f"the record {args.database} holds no run {args.run} ({record.runs_held()})")
        if args.action == "export":
            try:
                n = record.export_csv(args.csv, run_id=args.run)
            except OSError as exc:
                return fail(f"cannot write --csv {args.csv}: {exc.strerror or exc}")
            print(f"{n} rows written to {args.csv}", file=sys.stderr)
        elif args.action == "rules":
            return _rules(record, args)
        else:
            print(json_text(record.summary(run_id=args.run), indent=1))
    finally:
        record.close()
    return Exit.DONE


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
