"""``fibrobot autograsp`` (``record`` and ``replay`` are :mod:`.record`'s).

autograsp JSON (schema_version 1)::

    {"schema_version": 1, "mode", "trials", "scenes", "graspable_fraction",
     "success_rate", "successes", "failures": {CAUSE: COUNT}, "mean_cycle_s",
     "mean_compute_s", "cycles": [{"seed", "outcome", "cause", "cycle_s", "compute_s"}],
     "run_folder", "record", "wall_s"}

``success_rate`` = successes / attempted graspable targets; ``mean_cycle_s``
= simulated hardware time plus computation per attempted cycle;
``mean_compute_s`` the computation alone; ``graspable_fraction`` = share of
the scenes' objects (fibers, or bonds) judged graspable.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from fibrobot_core.automation.override import TerminalSupervisor
from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.cli.common import EXIT_CANCELLED, Exit, check_output_file, fail, print_error
from fibrobot_core.cli.interrupt import ctrl_c_stops
from fibrobot_core.cli.params import params_from_args
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.station.station import Station
from fibrobot_core.station.trials import run_trials


def run_autograsp(args) -> int:
    if not args.sim:
        return fail("autograsp runs unattended cycles on generated scenes: it needs --sim "
                    "(on real hardware use the application)")
    try:
        profile = load_profile(args.rig or builtin_profile(args.mode))
    except FibrobotError as exc:
        return fail(exc)
    if not profile.simulated:  # refused before any device is opened
        return fail(f"rig profile {profile.source} names real devices: unattended cycles on generated scenes run "
                    "on the simulated rig only (on real hardware use the application: fibrobot --rig P.toml)")
    if problem := check_output_file(args.json, "--json"):  # before the session: the report is never lost
        return fail(problem)
    try:
        run_params = params_from_args(args)  # (a bad file or preset: refused before anything opens)
    except FibrobotError as exc:
        return fail(exc)
    t0 = time.perf_counter()
    data = DataDir.chosen(args.data_dir)
    station = run = None
    faults = None
    base = Path(args.run_dir) if args.run_dir else data.runs
    try:  # the record first (refused before the session when it is not one), the run folder once the rig is open
        record = MeasurementRecord(base / "record.sqlite")
    except FibrobotError as exc:
        return fail(exc)
    try:
        station = Station(args.mode, profile=profile, zoom=args.zoom, calibration=args.calibration,
                          data=data, progress=lambda m: print(m, file=sys.stderr, flush=True),
                          realtime=args.realtime, run_params=run_params)
        run = RunFolder(base, args.mode, record=record)  # (a refused calibration leaves no empty run behind)
        station.use_run(run)
        if args.faults:
            faults = station.inject_faults(args.faults)
        if args.supervised:
            station.supervisor = TerminalSupervisor(station.frames)
        with ctrl_c_stops(station):
            report = run_trials(station, args.trials, seed=args.seed)
        if faults is not None:
            report["faults"] = {"spec": args.faults, **faults}
            report["incidents"] = station.incidents()
    except KeyboardInterrupt:  # while opening (or a second Ctrl-C): nothing was attempted yet, or at once
        if station is not None:
            station.stop_all("Ctrl-C pressed")
        print_error("interrupted (Ctrl-C) before the trials could report; every axis was stopped")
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
    report["run_folder"] = str(run.folder)
    report["record"] = str(run.record.path)
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    text = json_text(report, indent=1)
    if args.json:
        write_text_atomically(Path(args.json), text)
    else:
        print(text)
    print(f"{report['successes']} of {len(report['cycles'])} attempted ({100 * report['success_rate']:.0f}%), "
          f"{report['scenes']} scenes, graspable fraction {report['graspable_fraction']:.2f}, "
          f"mean cycle {report['mean_cycle_s']:.1f} s (compute {report['mean_compute_s']:.2f} s); "
          f"run folder {run.folder}", file=sys.stderr)
    if report.get("stopped"):
        print_error(f"stopped ({report['stopped']}) after {len(report['cycles'])} of {args.trials} attempts; "
                    "the rig was left in its safe state; the report holds what was done")
        return EXIT_CANCELLED
    if report.get("ended"):
        print_error(f"the trials ended after {len(report['cycles'])} of {args.trials} attempts: {report['ended']}")
        return Exit.NOT_MET
    return 0
