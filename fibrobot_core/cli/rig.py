"""``fibrobot rig-check``: connect every device of a rig profile and print
its state, and the state of the rig's calibrations; the bench that the
``--rig``, ``--sim`` and ``--realtime`` of the commands that touch hardware
ask for."""

from __future__ import annotations

import argparse
from pathlib import Path

from fibrobot_core.calibration.store import CalibrationStore, check_calibration
from fibrobot_core.cli.common import fail
from fibrobot_core.errors import FibrobotError, ParameterError
from fibrobot_core.hardware.force_sensors import ForceOverload
from fibrobot_core.hardware.frame_sync import DEFAULT_SYNC, spread_s
from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.station.bench import Bench, open_bench
from fibrobot_core.station.data_dir import DataDir


def open_bench_from_args(args: argparse.Namespace, **setup) -> Bench:
    """The bench the arguments ask for; :class:`FibrobotError` with the reason when it cannot be."""
    profile = load_profile(args.rig)
    if args.sim and not profile.simulated:
        raise ParameterError(f"--sim needs a simulated rig profile; {profile.source} has real devices "
                             "(leave out --sim to use them)")
    if profile.simulated and not args.sim and args.sim_flag_required:
        raise ParameterError(f"rig profile {profile.source} is simulated: add --sim, or give a real rig's "
                             "profile with --rig")
    if args.realtime and not profile.simulated:
        raise ParameterError("--realtime applies to the simulated rig only (real hardware always runs in real time)")
    # the force sensors' calibrations of the data folder, as the station applies them
    setup.setdefault("force_calibrations", DataDir.chosen(getattr(args, "data_dir", None))
                     .force_calibrations(profile.name))
    return open_bench(profile, realtime=args.realtime, **setup)


def _force_reading(sensor) -> str:
    try:
        return f"reads {sensor.read().force_uN:+.1f} µN"
    except ForceOverload as exc:
        return f"saturated ({exc})"


def run_rig_check(args: argparse.Namespace) -> int:
    if args.calibrations is not None and not Path(args.calibrations).is_dir():
        what = "does not exist" if not Path(args.calibrations).exists() else "is not a folder"
        return fail(f"--calibrations {args.calibrations} {what}: give a calibration store folder "
                    "(default: the rig's, in the data folder)")
    try:
        bench = open_bench_from_args(args, zoom=args.zoom)
    except FibrobotError as exc:
        return fail(exc)
    rig, profile = bench.rig, bench.profile
    try:
        clock = "virtual" if bench.virtual_time else "real"
        print(f"rig: {profile.name} (" + (f"simulated, {clock} clock" if bench.simulated else "real hardware") + ")")
        for spec in profile.controllers:
            ctl = rig.controllers[spec.name]
            unreferenced = [ch for ch, ok in ctl.referenced.items() if not ok]
            print(f"  controller {spec.name} ({spec.url}): connected, {ctl.n_channels} channels"
                  + (f", NOT REFERENCED: channels {unreferenced}" if unreferenced else ", all referenced")
                  + (f", keep-alive {spec.keep_alive_ms} ms" if spec.keep_alive_ms else ", keep-alive off"))
        unreferenced_axes = rig.unreferenced()
        if unreferenced_axes:
            print(f"  to do: {len(unreferenced_axes)} axes are not referenced ({', '.join(unreferenced_axes)}): "
                  "their positions are unknown and every absolute move is refused; run "
                  f"`fibrobot reference{' --rig ' + args.rig if args.rig else ''}` (or Rig > Reference all axes "
                  "in the application) with the grippers' way clear")
        positions = rig.positions()
        for spec in profile.axes:
            unit = "deg" if spec.kind == "rotary" else "µm"
            lo, hi = spec.limits
            print(f"  {spec.name:<10} {positions[spec.name]:12.3f} {unit:<3}  limits {lo:g} .. {hi:g}")
        if rig.optics is not None:
            homed = rig.optics.homed_motors
            print(f"  optics ({profile.optics.url}): zoom {rig.optics.zoom():.2f}X, "
                  f"{rig.optics.um_per_px():.3f} µm/px, focus at {rig.optics.focus_steps()} steps"
                  + (f", homed at opening: motor{'s' if len(homed) > 1 else ''} {', '.join(map(str, homed))}"
                     if homed else ""))
        for light in (rig.backlight, rig.calibration_light):
            print(f"  light {light.describe()}")
        for sensor in rig.force_sensors.values():
            print(f"  force sensor {sensor.describe()}: {_force_reading(sensor)}")
        frames = bench.views()  # exposed after the last move, the stereo pair within its tolerance
        for cam, frame in zip(bench.cameras, frames):
            h, w = frame.image.shape
            print(f"  camera {cam.name!r}: {w} x {h} px, {cam.pixel_format} ({frame.image.dtype}), "
                  f"{'software-triggered' if cam.triggered else 'free-running'}, grabbed one frame; "
                  f"frames so far: {cam.stale} stale, {cam.dropped} dropped")
        if len(frames) > 1:
            print(f"  stereo pair: exposed {spread_s(frames) * 1000:.0f} ms apart "
                  f"(at most {DEFAULT_SYNC.pair_tolerance_ms:g} ms)")
        _print_calibration_status(bench, args.calibrations, args.data_dir)
    except FibrobotError as exc:
        return fail(exc)
    finally:
        bench.close()
    return 0


def _print_calibration_status(bench, folder: str | None, data_dir: str | None) -> None:
    """The newest calibration of each manipulator at the current zoom, and what is wrong with it."""
    store = CalibrationStore(Path(folder) if folder else DataDir.chosen(data_dir).calibrations(bench.profile.name))
    zoom = bench.rig.optics.zoom() if bench.rig.optics is not None else None
    for name in bench.rig.manipulators:
        cal = store.latest(name, zoom=zoom) or store.latest(name)
        if cal is None:
            print(f"  calibration {name}: none in {store.folder} (run fibrobot calibrate)")
            continue
        warnings: list[str] = []
        problems = check_calibration(cal, zoom=zoom, profile_name=bench.profile.name, rig=bench.identity(),
                                     warn=warnings.append)
        state = "; ".join(problems) if problems else "usable" + "".join(f" (warning: {w})" for w in warnings)
        print(f"  calibration {name}: {cal.path.name}: {state}")
    for problem in store.problems:
        print(f"  calibration store: {problem}")
