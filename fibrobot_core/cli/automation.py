"""``fibrobot autograsp`` (``record`` and ``replay`` are :mod:`.record`'s): two forms.

A session (``--until-success N`` and/or ``--max-attempts M``, on ``--rig P.toml``
or ``--sim``): cycles on the sample on the stage until N succeed, M are
attempted or nothing graspable is left, failed targets skipped
(:mod:`fibrobot_core.station.grasp_session`); it stops, in the safe state, on
a fault that needs a person (the CLI has nobody to resume it: the report says
why).  Session JSON (schema_version 1)::

    {"schema_version": 1, "mode", "state": "ended"|"paused", "reason", "paused_for", "goal_met",
     "until_success", "max_attempts", "successes", "attempted", "cycles",
     "attempts": [{"attempt", "outcome", "cause", "target_id", "where_um", "cycle_s", "skipped"}],
     "skipped": [{"kind", "where_um", "length_um", "cause", "target_id", "attempt"}],
     "rig", "simulated", "stopped", "run_folder", "record", "wall_s"}

Exit 0: ended (with ``--until-success``, its N successes reached); 1: ended
without them (attempts used up, nothing graspable left), or a cycle the rig
refused (e.g. not referenced); 3: a fault that needs a person; 130: Ctrl-C.

Trials (``--sim --mode M --trials N``), autograsp JSON (schema_version 1)::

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
from fibrobot_core.station.grasp_session import GraspSession, SessionGoal
from fibrobot_core.station.station import Station
from fibrobot_core.station.trials import run_trials

TWO_FORMS = ("give --until-success N and/or --max-attempts M (a session on the sample on the stage: --rig P.toml "
             "or --sim), or --sim --mode M --trials N (simulated trials, each on a generated scene)")


def run_autograsp(args) -> int:
    if args.until_success is not None or args.max_attempts is not None:
        if args.trials is not None:
            return fail(f"--trials and --until-success / --max-attempts are two forms of autograsp: {TWO_FORMS}")
        return run_session(args)
    if args.trials is None or args.mode is None:
        return fail(f"autograsp needs {'--mode with ' if args.trials is not None else ''}its form: {TWO_FORMS}")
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
        _close(station, run, record)
    _write_report(report, run, args, t0)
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


def profile_on_the_stage(args, mode: str, what: str = "the session"):
    """The rig profile of a command that works on the sample on the stage (``--rig P.toml`` naming real
    hardware, or ``--sim`` and the mode's simulated rig), or (None, exit status) when the options do not fit."""
    try:
        profile = load_profile(args.rig or builtin_profile(mode))
    except FibrobotError as exc:
        return None, fail(exc)
    if args.sim and not profile.simulated:
        return None, fail(f"--sim needs a simulated rig profile; {profile.source} has real devices (leave out "
                          f"--sim to run {what} on them)")
    if profile.simulated and not args.sim:
        return None, fail(f"rig profile {profile.source} is the simulated rig: add --sim, or give --rig P.toml "
                          "naming real hardware")
    return profile, None


def _session_profile(args):
    """The session's rig profile and mode, or (None, exit status) when the options do not fit."""
    profile, status = profile_on_the_stage(args, args.mode or "dry-fiber")
    if profile is None:
        return None, None, status
    if not profile.simulated and (args.realtime or args.faults):
        return None, None, fail(f"{'--realtime' if args.realtime else '--faults'} applies to the simulated rig only")
    mode = args.mode or ("wet" if profile.layout == "top" else "dry-fiber")
    return profile, mode, None


def run_session(args) -> int:
    """A session on the sample on the stage (a real rig's, or the simulated rig's generated one)."""
    profile, mode, status = _session_profile(args)
    if profile is None:
        return status
    if problem := check_output_file(args.json, "--json"):
        return fail(problem)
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
                          progress=say, realtime=args.realtime, seed=args.seed)
        run = RunFolder(base, mode, record=record)
        station.use_run(run)
        if args.faults:
            station.inject_faults(args.faults)
        if args.supervised:
            station.supervisor = TerminalSupervisor(station.frames)
        goal = SessionGoal(args.until_success, args.max_attempts)
        say(f"session on the sample on the stage of {profile.name}: {goal.describe()}")

        def on_cycle(result) -> None:
            say(f"cycle {session.cycles + 1}: {result.outcome}" + (f" - {result.cause}" if result.cause else "")
                + f" ({result.cycle_s:.1f} s)")

        session = GraspSession(station, goal, on_cycle=on_cycle)
        with ctrl_c_stops(station):
            report = session.run()
        report.update(rig=profile.name, simulated=station.simulated,
                      stopped=station.latch.reason if station.stopped else None)
    except KeyboardInterrupt:  # while opening (or a second Ctrl-C)
        if station is not None:
            station.stop_all("Ctrl-C pressed")
        print_error("interrupted (Ctrl-C) before the session could report; every axis was stopped")
        return EXIT_CANCELLED
    except FibrobotError as exc:
        return fail(exc)
    finally:
        _close(station, run, record)
    _write_report(report, run, args, t0)
    say(f"{report['successes']} of {report['attempted']} attempts succeeded, {len(report['skipped'])} targets "
        f"skipped; session {report['state']}: {report['reason']}; run folder {run.folder}")
    return session_status(report)


def session_status(report: dict) -> int:
    """The exit status of a session's report (docs/cli.md)."""
    if report["state"] == "ended":
        return Exit.DONE if report["goal_met"] or report["until_success"] is None else Exit.NOT_MET
    kind = report["paused_for"]
    if kind == "stopped" or report.get("stopped"):
        print_error(f"stopped ({report.get('stopped') or report['reason']}) after {report['attempted']} attempts; "
                    "the rig was left in its safe state; the report holds what was done")
        return EXIT_CANCELLED
    print_error(f"the session stopped: {report['reason']}")
    return Exit.DEVICE_FAULT if kind == "fault" else Exit.NOT_MET


def _close(station, run, record) -> None:
    """The station, then the run folder (its record with it), or the record alone when no run was made."""
    if station is not None:
        station.close()
    if run is not None:
        run.close()
    else:
        record.close()


def _write_report(report: dict, run, args, t0: float) -> None:
    """Where the run went and how long it took, added to ``report``; then the JSON to --json or stdout."""
    report["run_folder"] = str(run.folder)
    report["record"] = str(run.record.path)
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    text = json_text(report, indent=1)
    if args.json:
        write_text_atomically(Path(args.json), text)
    else:
        print(text)
