"""The ``fibrobot`` command.

Subcommands:
  analyze   2D analysis of image files -> JSON and overlay PNGs
  evaluate  compare wet-mode grasp choices with an operator's CSV
  params    print every parameter with its default, unit and range (TOML)
  rig-check connect every device of a rig profile and print its state
  sim-serve serve a simulated SmarAct MCS controller unit over TCP (127.0.0.1)
  sim-scene render a generated scene on the simulated rig: views + ground truth
  calibrate calibrate the cameras against each manipulator (DLT, validation, store)

Exit status: 0 when every image was analysed, 2 when any input was bad (the
good ones are still analysed and written).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from fibrobot_core import __version__
from fibrobot_core.errors import FibrobotError, ParameterError
from fibrobot_core.files import write_text_atomically
from fibrobot_core.modes import MODES

EXIT_BAD_INPUT = 2


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be zero or more")
    return value


def _fraction(text: str) -> float:
    value = _non_negative_float(text)
    if value > 0.5:
        raise argparse.ArgumentTypeError(f"{text!r}: a fraction from 0 to 0.5")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _pixel_size(text: str) -> float:
    from fibrobot_core.vision.limits import MAX_UM_PER_PX, MIN_UM_PER_PX

    value = _positive_float(text)
    if not MIN_UM_PER_PX <= value <= MAX_UM_PER_PX:
        raise argparse.ArgumentTypeError(
            f"a pixel size from {MIN_UM_PER_PX:g} to {MAX_UM_PER_PX:g} µm, got {text!r}"
        )
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fibrobot", description="Fibrobot operator software")
    parser.add_argument("--version", action="version", version=f"fibrobot {__version__}")
    sub = parser.add_subparsers(dest="command")
    an = sub.add_parser("analyze", help="2D analysis of fiber images: JSON and overlays")
    an.add_argument("images", nargs="+", metavar="IMAGE", help="TIFF, PNG, JPEG or BMP files")
    an.add_argument("--um-per-px", type=_pixel_size, help="pixel size in µm (one-view modes; stereo: from the "
                                                           "calibration)")
    an.add_argument("--calibration", metavar="CAL", help="stereo: a calibration file, or a calibration store folder "
                                                          "(the newest of each manipulator); IMAGEs come in pairs")
    an.add_argument("--camera-matrices", metavar="M.json", help='stereo: {"P1": 3x4, "P2": 3x4} instead of a '
                                                                 "calibration (pixels from µm)")
    an.add_argument("--frame", choices=("N", "W", "S"), help="stereo: the manipulator frame of the output (default N)")
    an.add_argument("--zoom", type=_positive_float, help="stereo: the images' zoom; a calibration at another zoom "
                                                         "is refused")
    an.add_argument("--params", metavar="P.toml", help="parameter file (`fibrobot params` prints a template)")
    an.add_argument("--json", metavar="OUT", help="write the results here (default: standard output)")
    an.add_argument("--overlay-dir", metavar="DIR", help="write one overlay PNG per image here")
    an.add_argument("--mode", choices=MODES, default="wet",
                    help="wet: one camera, 2D grasp pairs (default); dry-fiber, bond: the 2D analysis of one view")
    ev = sub.add_parser("evaluate", help="compare wet-mode grasp choices with an operator's (sensitivity, ...)")
    ev.add_argument("images", nargs="+", metavar="IMAGE")
    ev.add_argument("--truth", required=True, metavar="OPERATOR.csv",
                    help="CSV with columns image,u1,v1,u2,v2: one row per fiber the operator would grasp")
    ev.add_argument("--um-per-px", type=_pixel_size, required=True, help="pixel size in µm")
    ev.add_argument("--tolerance-um", type=_positive_float, default=150.0,
                    help="grasp-point midpoints this close are the same choice (default 150)")
    ev.add_argument("--params", metavar="P.toml", help="parameter file")
    ev.add_argument("--json", metavar="OUT", help="also write the figures as JSON here")
    sub.add_parser("params", help="print all parameters with defaults, units and ranges as TOML")
    rc = sub.add_parser("rig-check", help="connect every device of a rig profile and print its state")
    add_rig_arguments(rc)
    rc.add_argument("--calibrations", metavar="DIR", help="calibration store to report on (default: the rig's)")
    rc.add_argument("--zoom", type=_positive_float, default=3.0, help="simulated rig: the optics' zoom (default 3)")
    cal = sub.add_parser("calibrate", help="calibrate both cameras against each manipulator (normalized DLT), "
                                           "validate, and store the result")
    add_rig_arguments(cal, sim_flag_required=True)
    cal.add_argument("--manipulator", default="all", choices=("N", "W", "S", "all"),
                     help="which manipulator (default: all, in turn; real hardware: one at a time)")
    cal.add_argument("--zoom", type=_positive_float, help="optics zoom factor (simulated rig default: 3)")
    cal.add_argument("--seed", type=int, default=0, help="simulated rig: scene and noise seed (default 0)")
    cal.add_argument("--out", metavar="DIR", help="calibration store folder (default: calibrations/<rig name>/ "
                                                   "beside the rig profile)")
    cal.add_argument("--json", metavar="REPORT", help="also write the report as JSON here")
    cal.add_argument("--marker-noise-px", type=_non_negative_float, default=0.2,
                     help="simulated rig: noise added to the rendered marker position, px per axis (default 0.2)")
    cal.add_argument("--outlier-fraction", type=_fraction, default=0.0,
                     help="simulated rig: share of frames with a wrong marker position (default 0)")
    sc = sub.add_parser("sim-scene", help="render a generated scene on the simulated rig: each camera's view "
                                          "(PNG) and the ground truth (truth.json)")
    sc.add_argument("--out", required=True, metavar="DIR", help="folder for view1.png, view2.png, truth.json")
    sc.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    sc.add_argument("--zoom", type=_positive_float, default=2.0, help="optics zoom factor (default 2)")
    sc.add_argument("--rig", metavar="P.toml", help="simulated rig profile (default: Fibrobot II; "
                                                    "Fibrobot I's gives one top view of wet fibers)")
    ag = sub.add_parser("autograsp", help="unattended grasp cycles on generated scenes of the simulated rig")
    add_rig_arguments(ag, sim_flag_required=True)
    ag.add_argument("--mode", choices=("wet", "dry-fiber", "bond"), required=True,
                    help="wet: Fibrobot I's top camera; dry-fiber, bond: Fibrobot II's two views")
    ag.add_argument("--trials", type=int, required=True, help="graspable targets to attempt")
    ag.add_argument("--seed", type=int, default=0, help="first scene's seed; each cycle takes the next (default 0)")
    ag.add_argument("--run-dir", metavar="DIR", default="runs",
                    help="where the run folder goes, and the measurement record DIR/record.sqlite (default runs)")
    ag.add_argument("--json", metavar="OUT", help="write the report here (default: standard output)")
    ag.add_argument("--calibration", metavar="CAL", help="calibration store folder or file (default: calibrate "
                                                         "the simulated rig first, into the run folder)")
    ag.add_argument("--zoom", type=_positive_float, default=2.0, help="optics zoom factor (default 2)")
    ag.add_argument("--supervised", action="store_true",
                    help="stop before each first motion: accept, reject or override the grasp points on the terminal")
    rec = sub.add_parser("record", help="the measurement record: summary statistics or CSV export")
    rec.add_argument("action", choices=("summary", "export"))
    rec.add_argument("database", metavar="RECORD.sqlite")
    rec.add_argument("--csv", metavar="OUT", help="export: the CSV file to write")
    rec.add_argument("--run", type=int, help="only this run (its id)")
    rp = sub.add_parser("replay", help="re-make a run's decisions offline from its folder")
    rp.add_argument("folder", metavar="RUN_FOLDER")
    ss = sub.add_parser("sim-serve", help="serve a simulated SmarAct MCS unit over TCP on 127.0.0.1")
    ss.add_argument("--port", type=int, required=True, help="TCP port (the real controller uses 5000)")
    ss.add_argument("--unit", type=int, default=0, choices=(0, 1),
                    help="controller unit of the default rig (0: manipulators N, S, W; 1: grippers and stages)")
    return parser


def add_rig_arguments(parser: argparse.ArgumentParser, *, sim_flag_required: bool = False) -> None:
    """``--rig``, ``--sim``, ``--realtime``: every command that touches hardware has them."""
    parser.add_argument("--rig", metavar="P.toml", help="rig profile (default: the simulated Fibrobot II)")
    parser.add_argument("--sim", action="store_true",
                        help="run on the simulated rig" + (" (required unless --rig names real hardware)"
                                                          if sim_flag_required else ""))
    parser.add_argument("--realtime", action="store_true",
                        help="with --sim: simulated motion takes real time (default: a virtual clock, so it "
                             "costs no wall time)")
    parser.set_defaults(sim_flag_required=sim_flag_required)


def open_bench_from_args(args: argparse.Namespace, **setup):
    """The bench the arguments ask for; :class:`FibrobotError` with the reason when it cannot be."""
    from fibrobot_core.hardware.profile import load_profile
    from fibrobot_core.station.bench import open_bench

    profile = load_profile(args.rig)
    if args.sim and not profile.simulated:
        raise ParameterError(f"--sim needs a simulated rig profile; {profile.source} has real devices "
                             "(leave out --sim to use them)")
    if profile.simulated and not args.sim and args.sim_flag_required:
        raise ParameterError(f"rig profile {profile.source} is simulated: add --sim, or give a real rig's "
                             "profile with --rig")
    if args.realtime and not profile.simulated:
        raise ParameterError("--realtime applies to the simulated rig only (real hardware always runs in real time)")
    return open_bench(profile, realtime=args.realtime, **setup)


def _print_calibration_status(bench, folder: str | None) -> None:
    """The newest calibration of each manipulator at the current zoom, and what is wrong with it."""
    from fibrobot_core.calibration.store import CalibrationStore, check_calibration, default_store_folder

    store = CalibrationStore(Path(folder) if folder else default_store_folder(bench.profile))
    zoom = bench.rig.optics.zoom() if bench.rig.optics is not None else None
    for name in bench.rig.manipulators:
        cal = store.latest(name, zoom=zoom) or store.latest(name)
        if cal is None:
            print(f"  calibration {name}: none in {store.folder} (run fibrobot calibrate)")
            continue
        problems = check_calibration(cal, zoom=zoom, profile_name=bench.profile.name)
        state = "; ".join(problems) if problems else "usable"
        print(f"  calibration {name}: {cal.path.name}: {state}")
    for problem in store.problems:
        print(f"  calibration store: {problem}")


def _rig_check(args: argparse.Namespace) -> int:
    try:
        bench = open_bench_from_args(args, zoom=args.zoom)
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    rig, profile = bench.rig, bench.profile
    try:
        clock = "virtual" if bench.virtual_time else "real"
        print(f"rig: {profile.name} (" + (f"simulated, {clock} clock" if bench.simulated else "real hardware") + ")")
        for spec in profile.controllers:
            ctl = rig.controllers[spec.name]
            unreferenced = [ch for ch, ok in ctl.referenced.items() if not ok]
            print(f"  controller {spec.name} ({spec.url}): connected, {ctl.n_channels} channels"
                  + (f", NOT REFERENCED: channels {unreferenced}" if unreferenced else ", all referenced"))
        positions = rig.positions()
        for spec in profile.axes:
            unit = "deg" if spec.kind == "rotary" else "µm"
            lo, hi = spec.limits
            print(f"  {spec.name:<10} {positions[spec.name]:12.3f} {unit:<3}  limits {lo:g} .. {hi:g}")
        if rig.optics is not None:
            print(f"  optics ({profile.optics.url}): zoom {rig.optics.zoom():.2f}X, "
                  f"{rig.optics.um_per_px():.3f} µm/px, focus at {rig.optics.focus_steps()} steps")
        for cam in bench.cameras:
            frame = cam.grab()
            h, w = frame.image.shape
            print(f"  camera {cam.name!r}: {w} x {h} px, {frame.image.dtype}, grabbed one frame")
        _print_calibration_status(bench, args.calibrations)
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        bench.close()
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from fibrobot_core.calibration.command import run_calibrate

    try:
        return run_calibrate(args, open_bench_from_args)
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _sim_scene(args: argparse.Namespace) -> int:
    from fibrobot_core.hardware.profile import load_profile
    from fibrobot_core.sim.export import export_views
    from fibrobot_core.station.bench import open_bench

    try:
        profile = load_profile(args.rig)
        if not profile.simulated:
            raise ParameterError(f"sim-scene needs a simulated rig profile; {profile.source} has real devices")
        bench = open_bench(profile, zoom=args.zoom, seed=args.seed)
        try:
            doc = export_views(bench.simulation, args.out, about={"seed": args.seed})
        finally:
            bench.close()
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    views = ", ".join(v["image"] for v in doc["capture"]["views"])
    print(f"{len(doc['fibers'])} fibers, {len(doc['bonds'])} bonds, {len(doc['debris'])} debris particles at "
          f"{doc['capture']['zoom']:.2f}X ({doc['capture']['um_per_px']:.3f} µm/px): {views}, truth.json in {args.out}")
    return 0


def _sim_serve(args: argparse.Namespace) -> int:
    from fibrobot_core.clock import RealClock
    from fibrobot_core.sim.mcs_simulator import default_unit
    from fibrobot_core.sim.tcp_server import McsTcpServer

    try:
        server = McsTcpServer(default_unit(args.unit, RealClock()), port=args.port)
    except OSError as exc:
        print(f"fibrobot: error: cannot listen on 127.0.0.1:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"simulated MCS unit {args.unit} listening on {server.url} (Ctrl-C stops it)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def _print_params() -> int:
    from fibrobot_core.analysis.params import VisionParams
    from fibrobot_core.params import commented_toml

    sys.stdout.write(commented_toml(VisionParams()))
    return 0


def _load_vision_params(path: str | None):
    from fibrobot_core.analysis.params import VisionParams
    from fibrobot_core.params import load_params

    return load_params(VisionParams, path) if path else VisionParams()


def _evaluate(args: argparse.Namespace) -> int:
    from fibrobot_core.analysis.image import analyze_image
    from fibrobot_core.grasp.evaluation import Agreement, compare_with_operator, read_operator_csv
    from fibrobot_core.vision.frames import as_grey_frame, read_image

    try:
        params = _load_vision_params(args.params)
        truth = read_operator_csv(args.truth)
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    names = {Path(n).name for n in args.images}
    for unknown in sorted(set(truth) - names):
        print(f"fibrobot: warning: {args.truth} lists {unknown!r}, which is not among the images", file=sys.stderr)
    total = Agreement()
    per_image = []
    status = 0
    n_choices = 0
    for name in args.images:
        try:
            frame, _ = as_grey_frame(read_image(name), name=name)
            result = analyze_image(frame, um_per_px=args.um_per_px, params=params, mode="wet")
        except Exception as exc:  # noqa: BLE001 - one bad image must not end the evaluation
            message = _one_line_error(name, exc)
            print(f"fibrobot: error: {message}", file=sys.stderr)
            per_image.append({"path": name, "error": message})
            status = EXIT_BAD_INPUT
            continue
        n_choices += len(truth.get(Path(name).name, []))
        agreement = compare_with_operator(result.objects, truth.get(Path(name).name, []),
                                          um_per_px=args.um_per_px, tolerance_um=args.tolerance_um)
        total.add(agreement)
        per_image.append({"path": name, "error": None, **agreement.to_dict()})
    summary = total.to_dict()

    def fmt(x, spec=".3f"):
        return "n/a" if x is None else format(x, spec)

    print(f"images {len(args.images)} ({sum(e['error'] is None for e in per_image)} analysed), "
          f"operator choices on them {n_choices}, tolerance {args.tolerance_um:g} µm")
    print(f"TP {total.tp}  FN {total.fn}  FP {total.fp}  TN {total.tn}")
    print(f"sensitivity {fmt(total.sensitivity)}  specificity {fmt(total.specificity)}  "
          f"mean grasp-point distance {fmt(total.mean_distance_um, '.1f')} µm")
    if args.json:
        document = {"schema_version": 1, "tolerance_um": args.tolerance_um, "total": summary, "images": per_image}
        try:
            write_text_atomically(Path(args.json), json.dumps(document, indent=1))
        except OSError as exc:
            print(f"fibrobot: error: cannot write {args.json}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    return status


def _analyze(args: argparse.Namespace) -> int:
    if args.calibration or args.camera_matrices:
        if args.mode == "wet":
            print("fibrobot: error: --calibration / --camera-matrices are for the stereo modes: add --mode dry-fiber "
                  "or --mode bond", file=sys.stderr)
            return EXIT_BAD_INPUT
        if args.calibration and args.camera_matrices:
            print("fibrobot: error: give --calibration or --camera-matrices, not both", file=sys.stderr)
            return EXIT_BAD_INPUT
        from fibrobot_core.stereo.command import run_stereo_analyze

        return run_stereo_analyze(args)
    if args.um_per_px is None:
        print("fibrobot: error: --um-per-px is required (or --calibration / --camera-matrices for stereo pairs)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    from fibrobot_core.analysis.image import SCHEMA_VERSION, analyze_image
    from fibrobot_core.analysis.overlay import write_overlay
    from fibrobot_core.vision.frames import as_grey_frame, read_image

    try:
        params = _load_vision_params(args.params)
    except FibrobotError as exc:
        print(f"fibrobot: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    overlay_dir = Path(args.overlay_dir) if args.overlay_dir else None
    if overlay_dir is not None:
        try:
            overlay_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"fibrobot: error: cannot create overlay folder {overlay_dir}: {exc.strerror}", file=sys.stderr)
            return EXIT_BAD_INPUT

    entries = []
    status = 0
    overlay_names: set[str] = set()
    for name in args.images:
        entry = {"path": name, "um_per_px": args.um_per_px, "mode": args.mode, "error": None, "warnings": [],
                 "objects": []}
        try:
            raw = read_image(name)
            frame, warnings = as_grey_frame(raw, name=name)
            result = analyze_image(frame, um_per_px=args.um_per_px, params=params, mode=args.mode)
            result.path = name
            result.warnings = warnings + result.warnings
            entry = result.to_dict()
            for w in result.warnings:
                print(f"fibrobot: warning: {w}", file=sys.stderr)
            if overlay_dir is not None:
                overlay = overlay_dir / _unique_overlay_name(Path(name), overlay_names)
                write_overlay(overlay, frame, result)
                entry["overlay"] = str(overlay)
        except Exception as exc:  # noqa: BLE001 - one bad image must not end the batch
            entry["error"] = _one_line_error(name, exc)
            print(f"fibrobot: error: {entry['error']}", file=sys.stderr)
            status = EXIT_BAD_INPUT
        entries.append(entry)

    document = {"schema_version": SCHEMA_VERSION, "images": entries}
    text = json.dumps(document, indent=1, ensure_ascii=False, allow_nan=False)
    if args.json:
        try:
            write_text_atomically(Path(args.json), text)
        except OSError as exc:
            print(f"fibrobot: error: cannot write {args.json}: {exc.strerror or exc}; "
                  "the results follow on standard output", file=sys.stderr)
            sys.stdout.write(text + "\n")  # do not lose the results
            return EXIT_BAD_INPUT
    else:
        sys.stdout.write(text + "\n")
    return status


def _one_line_error(name: str, exc: Exception) -> str:
    """What went wrong with one image, in one line for the operator."""
    if isinstance(exc, FibrobotError):
        return str(exc)
    if isinstance(exc, MemoryError):
        return f"{name}: not enough memory to analyse this image"
    if isinstance(exc, OSError):
        return f"{name}: {exc.strerror or exc}"
    # anything else is a bug: keep the batch going and say so
    return f"{name}: internal error ({type(exc).__name__}: {exc}); please report it"


def _unique_overlay_name(image: Path, used: set[str]) -> str:
    """``<stem>_overlay.png``, numbered when two images share a stem."""
    name = f"{image.stem}_overlay.png"
    n = 2
    while name in used:
        name = f"{image.stem}_{n}_overlay.png"
        n += 1
    used.add(name)
    return name


def main(argv: list[str] | None = None) -> int:
    try:
        return _run(argv)
    except BrokenPipeError:  # the output went to `head` or a closed pipe: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _run(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "analyze":
        return _analyze(args)
    if args.command == "evaluate":
        return _evaluate(args)
    if args.command == "rig-check":
        return _rig_check(args)
    if args.command == "sim-serve":
        return _sim_serve(args)
    if args.command == "sim-scene":
        return _sim_scene(args)
    if args.command == "calibrate":
        return _calibrate(args)
    if args.command == "params":
        return _print_params()
    if args.command in ("autograsp", "record", "replay"):
        from fibrobot_core.automation import command

        run = {"autograsp": command.run_autograsp_command, "record": command.run_record_command,
               "replay": command.run_replay_command}[args.command]
        return run(args)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
