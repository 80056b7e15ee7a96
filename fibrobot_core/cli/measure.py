"""``fibrobot measure``: force tests after each grasp, their results and curves in the record (issue 17).

``--sim`` runs ``--trials N`` cycles, each on a freshly generated sample of the simulated rig, each
followed by a ``--kind`` test when its grasp held; ``--rig P.toml`` (real hardware) runs them on the
sample on the stage.  ``--kind`` implies the mode (bond-shear: bond; tensile: dry-fiber).  The report
(JSON, :mod:`fibrobot_core.station.measurements`) goes to ``--json OUT`` or standard output; each
test's curve is in the run folder's ``tests/`` (HDF5) and its row in the record's ``tests`` table.

Exit 0: every trial ran its test; 1: some grasps did not hold (fewer tests than trials); 2: bad
input; 3: a fault; 130: Ctrl-C.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from fibrobot_core.automation.force_tests import EXTRA_MANIPULATORS, MODE_OF_KIND
from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.automation.sample_metadata import parse_pairs
from fibrobot_core.cli.automation import profile_on_the_stage
from fibrobot_core.cli.common import EXIT_CANCELLED, Exit, check_output_file, fail, print_error
from fibrobot_core.cli.interrupt import ctrl_c_stops
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.station.measurements import run_measurements, run_on_stage
from fibrobot_core.station.sensor_check import simulated_compliance_truth
from fibrobot_core.station.station import Station


def run_measure(args) -> int:
    mode = MODE_OF_KIND[args.kind]
    profile, status = profile_on_the_stage(args, mode, "the tests")
    if profile is None:
        return status
    if problem := check_output_file(args.json, "--json"):
        return fail(problem)
    try:
        metadata = parse_pairs(args.sample)
    except FibrobotError as exc:
        return fail(exc)
    t0 = time.perf_counter()
    data = DataDir.chosen(args.data_dir)
    base = Path(args.run_dir) if args.run_dir else data.runs
    try:
        record = MeasurementRecord(base / "record.sqlite")
    except FibrobotError as exc:
        return fail(exc)
    station = run = None
    say = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    try:
        station = Station(mode, profile=profile, zoom=args.zoom, calibration=args.calibration, data=data,
                          progress=say, realtime=args.realtime, seed=args.seed,
                          also_needs=EXTRA_MANIPULATORS.get(args.kind, ()))
        run = RunFolder(base, mode, record=record)
        run.write_sample_metadata(metadata.to_dict())
        station.use_run(run)
        with ctrl_c_stops(station):
            check = None
            if args.sensor_check == "first" and station.profile.force_reference is not None:
                check = station.check_sensors()
            if station.simulated:
                report = run_measurements(station, args.kind, args.trials, seed=args.seed)
            else:
                report = run_on_stage(station, args.kind, args.trials)
        report.update(rig=profile.name, simulated=station.simulated)
        used = station.rig_compliance  # (this session's check, or the last one kept)
        report["sensor_check"] = None if used is None else {**used.to_document(), "this_session": check is not None}
        if used is not None and station.simulated:
            report["sensor_check"]["truth"] = simulated_compliance_truth(station)
    except KeyboardInterrupt:
        if station is not None:
            station.stop_all("Ctrl-C pressed")
        print_error("interrupted (Ctrl-C) before the tests could report; every axis was stopped")
        return EXIT_CANCELLED
    except FibrobotError as exc:
        return fail(exc)
    finally:
        if station is not None:
            station.close()
        if run is not None:
            run.close()
        else:
            record.close()
    report["run_folder"], report["record"] = str(run.folder), str(run.record.path)
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    text = json_text(report, indent=1)
    if args.json:
        write_text_atomically(Path(args.json), text)
    else:
        print(text)
    s = report["summary"]
    peak = s.get("peak_force_uN") or {}
    say(f"{report['tested']} {args.kind} tests of {report['attempted']} attempted; failure modes "
        f"{s['failure_modes'] or 'none'}" + (f"; peak force median {peak['median']:.0f} µN" if peak else "")
        + f"; run folder {run.folder}")
    if report.get("stopped"):
        print_error(f"stopped ({report['stopped']}); the rig was left in its safe state; the report holds what "
                    "was done")
        return EXIT_CANCELLED
    if report.get("ended"):
        print_error(f"the tests ended early: {report['ended']}")
        return Exit.NOT_MET
    return Exit.DONE if report["tested"] == report["trials"] else Exit.NOT_MET
