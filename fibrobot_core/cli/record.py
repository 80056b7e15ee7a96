"""``fibrobot record`` (the measurement record: summary, CSV export) and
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
    if args.action == "export":
        if not args.csv:
            return fail("record export needs --csv OUT (the CSV file to write)")
        problem = check_output_file(args.csv, "--csv")
        if problem:
            return fail(problem)
    elif args.csv:
        return fail("--csv goes with record export")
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
