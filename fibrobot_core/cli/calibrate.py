"""``fibrobot calibrate``: the calibration run for one or all manipulators,
stored in the rig's calibration store, with a printed and a JSON report.

Report (schema_version 1)::

    {"schema_version": 1, "zoom": 3.0, "um_per_px": 1.496, "simulated": true,
     "manipulators": [{"name": "N",
                       "cameras": [{"name": "camera 1", "rms_px": 0.25, "max_px": 0.8,
                                    "distortion": {"applied": false, "max_shift_px": 0.4, "max_shift_sigma_px": 0.5,
                                                   "k1", "k2", "centre_px", "verdict": "..."},
                                    "jaw_heading_deg": 90.3}, ...],
                       "validation": {"mean_um": 0.55, "max_um": 1.4, "points": 144},
                       "rejected": [{"camera": "camera 1", "points": [17, 80]}, ...],
                       "marker_to_tip_um": [x, y, z] or null,
                       "rotary_axis": {"centre_um", "direction", "radius_um", "rms_um", "angles_deg"} or null,
                       "partial": false, "notes": [...], "wall_s": 25.0, "simulated_s": 131.3,
                       "saved_to": PATH}]}
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path

from fibrobot_core.calibration.run import (
    CalibrationCancelled,
    CalibrationInterrupted,
    CalibrationRun,
    CalibrationSettings,
)
from fibrobot_core.calibration.store import CalibrationStore, calibration_document
from fibrobot_core.cli.common import EXIT_CANCELLED, Exit, check_output_file, fail, print_error
from fibrobot_core.cli.rig import open_bench_from_args
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.hardware.referencing import manipulator_referenced, refuse_unreferenced
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.zoom import DEFAULT_ZOOM

SIM_DEFAULT_ZOOM = DEFAULT_ZOOM  # one default zoom for every front end
SIM_MARKER_NOISE_PX = 0.2


def manipulator_report(cal, saved_to: Path | None) -> dict:
    v = cal.validation
    return {
        "name": cal.manipulator,
        "cameras": [{"name": c.name, "rms_px": round(c.solve.error.rms_px, 4), "max_px": round(c.solve.error.max_px, 4),
                     "distortion": _distortion_report(c.distortion),
                     "jaw_heading_deg": None if c.jaw_heading_deg is None else round(c.jaw_heading_deg, 2)}
                    for c in cal.cameras],
        "validation": None if v is None else {"mean_um": round(v.mean_um, 4), "max_um": round(v.max_um, 4),
                                              "points": v.points},
        "rejected": [{"camera": c.name, "points": c.solve.rejected} for c in cal.cameras],
        "marker_to_tip_um": None if cal.marker_to_tip_um is None else [round(x, 3) for x in cal.marker_to_tip_um],
        "rotary_axis": None if cal.rotary_axis is None else cal.rotary_axis.to_dict(),
        "partial": cal.partial,
        "notes": list(cal.notes),
        "wall_s": round(cal.wall_s, 2),
        "simulated_s": round(cal.simulated_s, 2),
        "saved_to": None if saved_to is None else str(saved_to),
    }


def _distortion_report(d) -> dict | None:
    if d is None:
        return None
    return {"applied": d.applied, "max_shift_px": round(d.max_shift_px, 3),
            "max_shift_sigma_px": round(d.max_shift_sigma_px, 3), "k1": d.k1, "k2": d.k2,
            "centre_px": [round(x, 2) for x in d.centre_px], "verdict": d.verdict()}


def _print_summary(cal, saved_to, out=None) -> None:
    out = out or sys.stdout  # looked up now: the stream may have been replaced since import
    cams = ", ".join(f"{c.name} {c.solve.error.rms_px:.3f} px RMS (max {c.solve.error.max_px:.2f}, "
                     f"{len(c.solve.rejected)} rejected)" for c in cal.cameras)
    print(f"manipulator {cal.manipulator}: {len(cal.observations)} points; {cams}", file=out)
    for c in cal.cameras:
        if c.distortion is not None:
            print(f"  {c.name}: {c.distortion.verdict()}", file=out)
    v = cal.validation
    if v is not None:
        print(f"  validation ({v.method}, {v.points} points): mean {v.mean_um:.2f} µm, max {v.max_um:.2f} µm", file=out)
    if cal.marker_to_tip_um is not None:
        print("  marker-to-tip offset: " + ", ".join(f"{x:.1f}" for x in cal.marker_to_tip_um) + " µm", file=out)
    if cal.rotary_axis is not None:
        a = cal.rotary_axis
        print("  rotary axis through " + ", ".join(f"{x:.1f}" for x in a.centre_um) + " µm, direction "
              + ", ".join(f"{x:.4f}" for x in a.direction) + f" (fit {a.rms_um:.2f} µm RMS)", file=out)
    for note in cal.notes:
        print(f"  note: {note}", file=out)
    if saved_to:
        print(f"  saved to {saved_to}", file=out)


def run_calibrate(args) -> int:
    """The command; returns the exit status (0 done, 2 bad input, 3 a device fault (a run interrupted
    by one: what was measured is still solved and stored as partial), 130 cancelled)."""
    if problem := check_output_file(args.json, "--json"):  # before the run: the report is never lost
        return fail(problem)
    try:
        return _calibrate(args)
    except FibrobotError as exc:
        return fail(exc)


def _calibrate(args) -> int:
    sim_zoom = args.zoom if args.zoom is not None else SIM_DEFAULT_ZOOM
    bench = open_bench_from_args(args, zoom=sim_zoom, seed=args.seed)
    try:
        rig = bench.rig
        if not bench.simulated and args.zoom is not None:
            if rig.optics is None:
                raise BadInputError("--zoom needs motorized optics in the rig profile")
            rig.optics.set_zoom(args.zoom)
        names = list(rig.manipulators) if args.manipulator == "all" else [args.manipulator]
        if args.manipulator != "all" and args.manipulator not in rig.manipulators:
            raise BadInputError(f"no manipulator {args.manipulator!r} (this rig has {', '.join(rig.manipulators)})")
        for name in names:
            refuse_unreferenced(rig, name, f"calibration of {name} not started")
        if not bench.simulated and len(names) > 1:
            raise BadInputError("on real hardware calibrate one manipulator at a time (--manipulator N|W|S): "
                                "jog its jaw to the middle of both views first")
        if bench.simulated:
            bench.simulation.set_marker_noise(args.marker_noise_px, args.outlier_fraction, seed=args.seed)
        store = CalibrationStore(Path(args.out) if args.out else
                                 DataDir.chosen(args.data_dir).calibrations(bench.profile.name))
        settings = CalibrationSettings()
        reports = []
        status = 0
        for name in names:
            centre = bench.simulation.calibration_start(name) if bench.simulated else None
            cancel = threading.Event()
            run = CalibrationRun(bench, name, settings, centre_um=centre, cancel=cancel,
                                 progress=_progress_printer(name))
            try:
                cal = run.run()
            except KeyboardInterrupt:
                cancel.set()
                print(f"\nfibrobot: calibration of {name} cancelled; nothing saved for it", file=sys.stderr)
                return EXIT_CANCELLED
            except CalibrationInterrupted as exc:
                print_error(str(exc))
                try:
                    cal = run.solve_partial()
                except FibrobotError as why:
                    print(f"fibrobot: too few points to solve: {why}", file=sys.stderr)
                    return Exit.DEVICE_FAULT
                status = Exit.DEVICE_FAULT
            document = calibration_document(cal, profile=bench.profile, settings=settings,
                                            referenced=manipulator_referenced(rig, name))
            saved = store.save(document)
            _print_summary(cal, saved)
            reports.append(manipulator_report(cal, saved))
        optics = rig.optics
        report = {"schema_version": 1, "zoom": None if optics is None else round(optics.zoom(), 4),
                  "um_per_px": None if optics is None else round(optics.um_per_px(), 6),
                  "simulated": bench.simulated, "manipulators": reports}
        if args.json:
            write_text_atomically(Path(args.json), json_text(report, indent=1))
        return status
    except CalibrationCancelled as exc:
        print(f"fibrobot: {exc}", file=sys.stderr)
        return EXIT_CANCELLED
    finally:
        bench.close()


def _progress_printer(name: str):
    last = {}

    def progress(phase: str, done: int, total: int) -> None:
        step = max(1, total // 4)
        if done == total or done % step == 0:
            key = (phase, done)
            if key not in last:
                last[key] = True
                print(f"  {name} {phase}: {done}/{total}", file=sys.stderr, flush=True)

    return progress
