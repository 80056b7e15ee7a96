"""``fibrobot reference``: find the reference marks of a rig's axes after power-up.

The same procedure as the GUI's Rig > Reference (``Rig.reference``): the
profile's order (the manipulators' Z axes first, upward), each axis's own
search direction; Ctrl-C stops the searching axes (exit 130).  Prints each
axis's state after, and with ``--json`` writes per axis ``referenced`` and
its position (``position_um``, or ``position_deg`` for the rotary stage).
"""

from __future__ import annotations

import argparse
import json
import sys

from fibrobot_core.cli.common import Exit, check_output_file, fail, write_results
from fibrobot_core.cli.interrupt import ctrl_c_stops
from fibrobot_core.cli.rig import open_bench_from_args
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.hardware.referencing import reference_plan
from fibrobot_core.station.stop import StopLatch, Stopped

WARNING = ("the axes move to find their reference marks; their positions are unknown until then, so the "
           "keep-out zones cannot be checked: clear the grippers' way (Ctrl-C stops every axis)")


def axes_of(text: str, rig) -> list[str] | None:
    """``--axes``: "all" (None), a manipulator ("N": its x, y, z), or axis names separated by commas."""
    if text == "all":
        return None
    names: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if part in rig.manipulators:
            names += [f"{part}.{a}" for a in "xyz"]
        elif part in rig.axes:
            names.append(part)
        else:
            raise BadInputError(f"--axes {text}: {part!r} is neither a manipulator ({', '.join(rig.manipulators)}) "
                                f"nor an axis ({', '.join(rig.axes)})")
    return names


class _Stop:
    """Ctrl-C's stop for a procedure without a station: the latch on the rig (every axis stopped at once)."""

    def __init__(self, rig):
        self.latch = StopLatch()
        self.latch.attach(rig)

    def stop_all(self, reason: str) -> list[str]:
        return self.latch.trip(reason)


def run_reference(args: argparse.Namespace) -> int:
    problem = check_output_file(args.json, "--json")
    if problem:
        return fail(problem)
    try:
        bench = open_bench_from_args(args, reference=False)  # (the simulated rig: as powered up)
    except FibrobotError as exc:
        return fail(exc)
    rig = bench.rig
    try:
        axes = axes_of(args.axes, rig)
        plan = reference_plan(rig, axes)
        print(f"fibrobot: {WARNING}", file=sys.stderr)
        stop = _Stop(rig)

        def on_group(names, k, n) -> None:
            print(f"  [{k + 1}/{n}] referencing {', '.join(names)}", file=sys.stderr, flush=True)

        status = Exit.DONE
        try:
            with ctrl_c_stops(stop):
                rig.reference([n for g in plan for n in g], check=stop.latch.check, on_group=on_group)
        except Stopped:
            print("fibrobot: referencing stopped (Ctrl-C): the axes searching were stopped", file=sys.stderr)
            status = Exit.INTERRUPTED
        report = _report(rig)
    except FibrobotError as exc:
        return fail(exc)
    finally:
        bench.close()
    for name, state in report["axes"].items():
        where = state.get("position_um", state.get("position_deg"))
        unit = "µm" if "position_um" in state else "deg"
        print(f"  {name:<10} {'referenced' if state['referenced'] else 'NOT REFERENCED':<15} {where:12.3f} {unit}")
    if args.json:
        return write_results(json.dumps(report, indent=2), args.json, status)
    return status


def _report(rig) -> dict:
    out = {}
    unreferenced = set(rig.unreferenced())
    for name, axis in rig.axes.items():
        key = "position_deg" if axis.unit == "deg" else "position_um"
        out[name] = {"referenced": name not in unreferenced, key: round(axis.position(), 4)}
    return {"rig": rig.profile.name, "axes": out}
