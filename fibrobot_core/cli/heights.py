"""``fibrobot autofocus`` and ``fibrobot touch-down``: the heights measured on the rig.

autofocus JSON (schema_version 1)::

    {"schema_version": 1, "rig", "zooms": [{"zoom", "in_focus_steps", "width_steps", "frames", "curve"}]}

touch-down JSON (schema_version 1)::

    {"schema_version": 1, "rig", "heights_file",
     "manipulators": {NAME: {"contact_um", "glass_z_um", "expected_contact_z_um", "measured_at"}}}

``contact_um``: the manipulator's position (its frame, µm) when its tip met the glass; ``glass_z_um``:
the glass's height in its frame as the cycles use it (the contact plus the calibration's marker-to-tip).
Exit 0 done, 1 no glass found within the travel allowed, 2 bad input, 3 a device fault, 130 Ctrl-C.
"""

from __future__ import annotations

import sys

from fibrobot_core.automation.touch_down import TouchDownFailed
from fibrobot_core.cli.common import EXIT_CANCELLED, Exit, check_output_file, fail, write_results
from fibrobot_core.cli.interrupt import ctrl_c_stops
from fibrobot_core.cli.params import params_from_args
from fibrobot_core.errors import FibrobotError
from fibrobot_core.files import json_text
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from fibrobot_core.station.data_dir import DataDir
from fibrobot_core.station.heights import heights_store
from fibrobot_core.station.station import Station, Stopped


def _open(args):
    """The station of the command's rig, or (None, exit status)."""
    try:
        profile = load_profile(args.rig or builtin_profile("dry-fiber"))
    except FibrobotError as exc:
        return None, fail(exc)
    if profile.simulated and not args.sim:
        return None, fail(f"rig profile {profile.source} is the simulated rig: add --sim, or give --rig P.toml "
                          "naming real hardware")
    if problem := check_output_file(args.json, "--json"):
        return None, fail(problem)
    mode = "wet" if profile.layout == "top" else "dry-fiber"
    try:
        run_params = params_from_args(args)  # ([touch_down], [autofocus], [motion]: refused before the rig opens)
    except FibrobotError as exc:
        return None, fail(exc)
    try:
        station = Station(mode, profile=profile, zoom=args.zoom, calibration=args.calibration,
                          data=DataDir.chosen(args.data_dir), realtime=args.realtime, run_params=run_params,
                          progress=lambda m: print(m, file=sys.stderr, flush=True))
    except FibrobotError as exc:
        return None, fail(exc)
    except KeyboardInterrupt:
        return None, fail("interrupted (Ctrl-C) while opening the rig", EXIT_CANCELLED)
    return station, None


def run_autofocus(args) -> int:
    station, status = _open(args)
    if station is None:
        return status
    try:
        with ctrl_c_stops(station):
            sweeps = station.autofocus(args.zooms or None)
        report = {"schema_version": 1, "rig": station.profile.name,
                  "zooms": [s.to_document() for s in sweeps.values()]}
    except Stopped as exc:
        return fail(exc, EXIT_CANCELLED)
    except FibrobotError as exc:
        return fail(exc)
    finally:
        station.close()
    for s in sweeps.values():
        print(f"zoom {s.zoom:.2f}: in focus at {s.in_focus_steps} focus steps ({s.frames} frames)", file=sys.stderr)
    return write_results(json_text(report, indent=1), args.json, Exit.DONE)


def run_touch_down(args) -> int:
    station, status = _open(args)
    if station is None:
        return status
    names = [n.strip() for n in args.manipulators.split(",") if n.strip()] if args.manipulators else None
    try:
        with ctrl_c_stops(station):
            found = station.touch_down(names)
        report = {"schema_version": 1, "rig": station.profile.name, "heights_file": str(heights_store(station).path),
                  "manipulators": {n: {**t.to_document(), "glass_z_um": round(station.frames[n].glass_z_um, 3)}
                                   for n, t in found.items()}}
    except Stopped as exc:
        return fail(exc, EXIT_CANCELLED)
    except TouchDownFailed as exc:
        return fail(exc, Exit.NOT_MET)
    except FibrobotError as exc:
        return fail(exc)
    finally:
        station.close()
    return write_results(json_text(report, indent=1), args.json, Exit.DONE)
