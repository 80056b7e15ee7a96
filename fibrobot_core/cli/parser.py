"""The ``fibrobot`` command line: every headless command and its options.

:func:`add_commands` adds them to a subparsers action, so that the
application's own ``fibrobot`` parser (:mod:`fibrobot_gui.cli`) lists them
beside ``gui`` under one help; :func:`build_parser` is the headless one.
Nothing here imports more than the standard library and the base layer:
``fibrobot --help`` stays instant, and each command's module is imported
when the command runs.
"""

from __future__ import annotations

import argparse
import math

from fibrobot_core import __version__
from fibrobot_core.modes import MODES
from fibrobot_core.zoom import DEFAULT_ZOOM

PROG = "fibrobot"
DESCRIPTION = "Fibrobot operator software"

#: command -> the module of fibrobot_core.cli that runs it (imported when the command runs)
COMMANDS = {
    "analyze": "images", "evaluate": "images", "params": "params",
    "rig-check": "rig", "reference": "reference", "profile": "profile", "calibrate": "calibrate",
    "sim-scene": "sim", "sim-serve": "sim",
    "autograsp": "automation", "record": "record", "replay": "record",
    "autofocus": "heights", "touch-down": "heights", "measure": "measure",
}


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


def _integer(text: str, low: int, high: int | None, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"{what}, got {text!r}")
    return value


def _run_ref(text: str) -> str:
    """A run: its id (a whole number from 1) or its run folder's name."""
    text = text.strip()
    if not text:
        raise argparse.ArgumentTypeError("give the run's id or its run folder's name")
    if text.lstrip("-").isdigit() and int(text) < 1:
        raise argparse.ArgumentTypeError(f"a run id is a whole number from 1, got {text!r}")
    return text


def _count(text: str) -> int:
    return _integer(text, 1, None, "at least 1")


def _seed(text: str) -> int:
    return _integer(text, 0, None, "a seed is zero or more")


def _port(text: str) -> int:
    return _integer(text, 0, 65535, "a TCP port from 1 to 65535 (0: any free port)")


def _pixel_size(text: str) -> float:
    # imported here: the vision package loads its compiled kernels, which `fibrobot --help` does not need
    from fibrobot_core.vision.limits import MAX_UM_PER_PX, MIN_UM_PER_PX

    value = _positive_float(text)
    if not MIN_UM_PER_PX <= value <= MAX_UM_PER_PX:
        raise argparse.ArgumentTypeError(
            f"a pixel size from {MIN_UM_PER_PX:g} to {MAX_UM_PER_PX:g} µm, got {text!r}"
        )
    return value


def new_parser(description: str = DESCRIPTION, epilog: str | None = None) -> argparse.ArgumentParser:
    """The top-level ``fibrobot`` parser without commands: ``--version`` and help."""
    parser = argparse.ArgumentParser(prog=PROG, description=description, epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The headless ``fibrobot`` parser (``python -m fibrobot_core.cli``)."""
    parser = new_parser(epilog="Options go after the command: fibrobot COMMAND --help lists them.")
    add_commands(parser.add_subparsers(dest="command", metavar="COMMAND", title="commands"))
    return parser


def add_commands(sub) -> None:
    """Add every headless command to ``sub`` (an ``add_subparsers()`` action); each takes ``--data-dir``."""
    an = sub.add_parser("analyze", help="2D analysis of fiber images (or 3D of stereo pairs): JSON and overlays")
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
    add_params_arguments(an)
    an.add_argument("--json", metavar="OUT", help="write the results here (default: standard output)")
    an.add_argument("--overlay-dir", metavar="DIR", help="write one overlay PNG per image here")
    an.add_argument("--mode", choices=MODES, default="wet",
                    help="wet: one camera, 2D grasp pairs (default); dry-fiber, bond: the 2D analysis of one view")
    an.add_argument("--jobs", metavar="N", default="1",
                    help="analyse the images in N processes (0: one per core; default 1); the output is the same")
    ev = sub.add_parser("evaluate", help="compare wet-mode grasp choices with an operator's (sensitivity, ...)")
    ev.add_argument("images", nargs="+", metavar="IMAGE")
    ev.add_argument("--truth", required=True, metavar="OPERATOR.csv",
                    help="CSV with columns image,u1,v1,u2,v2: one row per fiber the operator would grasp")
    ev.add_argument("--um-per-px", type=_pixel_size, required=True, help="pixel size in µm")
    ev.add_argument("--tolerance-um", type=_positive_float, default=150.0,
                    help="an operator's grasp point this close to an object's pixels is on it (default 150)")
    add_params_arguments(ev)
    ev.add_argument("--json", metavar="OUT", help="also write the figures as JSON here")
    pa = sub.add_parser("params", help="print every parameter set (vision, grasp rules, 3D, motion) with defaults, "
                                       "units and ranges as TOML; the presets")
    add_params_arguments(pa, what="print this preset's values (and the file's over it)")
    pa.add_argument("--out", metavar="P.toml", help="write the commented TOML here (default: standard output): "
                                                    "a template to edit and pass with --params")
    pa.add_argument("--presets", action="store_true", help="list the presets (shipped and the data folder's "
                                                           "presets/), one a line, and what each is for")
    rc = sub.add_parser("rig-check", help="connect every device of a rig profile and print its state")
    add_rig_arguments(rc)
    rc.add_argument("--calibrations", metavar="DIR", help="calibration store to report on (default: the rig's)")
    rc.add_argument("--zoom", type=_positive_float, default=DEFAULT_ZOOM,
                    help=f"simulated rig: the optics' zoom (default {DEFAULT_ZOOM:g})")
    rf = sub.add_parser("reference", help="find the reference marks of the rig's axes (after power-up: positions "
                                          "are unknown and absolute moves refused until then)")
    add_rig_arguments(rf)
    rf.add_argument("--axes", default="all", metavar="all|N|N.x,N.y",
                    help="which axes: all (default, in the profile's order: Z axes first), a manipulator's three, "
                         "or axis names separated by commas")
    rf.add_argument("--json", metavar="OUT", help="also write each axis's state (referenced, position) as JSON here")
    pr = sub.add_parser("profile", help="check rig profiles offline (no hardware): every problem, one line each")
    pr.add_argument("action", choices=("check",))
    pr.add_argument("profiles", nargs="+", metavar="P.toml", help="rig profiles to check")
    cal = sub.add_parser("calibrate", help="calibrate both cameras against each manipulator (normalized DLT), "
                                           "validate, and store the result")
    add_rig_arguments(cal, sim_flag_required=True)
    cal.add_argument("--manipulator", default="all", choices=("N", "W", "S", "all"),
                     help="which manipulator (default: all, in turn; real hardware: one at a time)")
    cal.add_argument("--zoom", type=_positive_float,
                     help=f"optics zoom factor (simulated rig default: {DEFAULT_ZOOM:g})")
    cal.add_argument("--seed", type=_seed, default=0, help="simulated rig: scene and noise seed (default 0)")
    cal.add_argument("--out", metavar="DIR", help="calibration store folder (default: the data folder's "
                                                   "calibrations/<rig>/)")
    cal.add_argument("--json", metavar="REPORT", help="also write the report as JSON here")
    cal.add_argument("--marker-noise-px", type=_non_negative_float, default=0.2,
                     help="simulated rig: noise added to the rendered marker position, px per axis (default 0.2)")
    cal.add_argument("--outlier-fraction", type=_fraction, default=0.0,
                     help="simulated rig: share of frames with a wrong marker position (default 0)")
    sc = sub.add_parser("sim-scene", help="render a generated scene on the simulated rig: each camera's view "
                                          "(PNG) and the ground truth (truth.json)")
    sc.add_argument("--out", required=True, metavar="DIR", help="folder for view1.png, view2.png, truth.json")
    sc.add_argument("--seed", type=_seed, default=0, help="scene seed (default 0)")
    sc.add_argument("--zoom", type=_positive_float, default=DEFAULT_ZOOM, help="optics zoom factor (default 2)")
    sc.add_argument("--rig", metavar="P.toml", help="simulated rig profile (default: Fibrobot II; "
                                                    "Fibrobot I's gives one top view of wet fibers)")
    ss = sub.add_parser("sim-serve", help="serve a simulated SmarAct MCS unit over TCP on 127.0.0.1")
    ss.add_argument("--port", type=_port, required=True, help="TCP port (the real controller uses 5000)")
    ss.add_argument("--unit", type=int, default=0, choices=(0, 1, 2),
                    help="simulated controller unit (0: manipulators N, S, W; 1: grippers and stages; 2: Fibrobot I's "
                         "voltage grippers and stages)")
    ag = sub.add_parser("autograsp", help="a grasp session on the sample on the stage (a real rig or the simulated "
                                          "one), or unattended trials on generated scenes of the simulated rig",
                        description="Two forms.  A session: --until-success N and/or --max-attempts M, on the "
                                    "sample on the stage of --rig P.toml (a real rig) or --sim; failed targets "
                                    "are skipped for the rest of the session, and it ends at N successes, M "
                                    "attempts or when nothing graspable is left, or stops on a fault that needs "
                                    "a person.  Trials: --sim --mode M --trials N, each cycle on a freshly "
                                    "generated scene.")
    add_rig_arguments(ag, sim_flag_required=True)
    ag.add_argument("--mode", choices=("wet", "dry-fiber", "bond"),
                    help="wet: Fibrobot I's top camera; dry-fiber, bond: Fibrobot II's two views (required with "
                         "--trials; a session's default: the rig's, wet on a top camera, else dry-fiber)")
    ag.add_argument("--until-success", type=_count, metavar="N",
                    help="a session: end once N cycles have succeeded")
    ag.add_argument("--max-attempts", type=_count, metavar="M",
                    help="a session: end once M cycles have been attempted (a cycle that finds nothing to grasp "
                         "is no attempt)")
    ag.add_argument("--trials", type=_count, help="simulated trials: graspable targets to attempt, each on a fresh "
                                                  "generated scene")
    ag.add_argument("--seed", type=_seed, default=0, help="first scene's seed; each cycle takes the next (default 0; "
                                                          "a session on the simulated rig: its sample's)")
    ag.add_argument("--run-dir", metavar="DIR",
                    help="where the run folder goes, and the measurement record DIR/record.sqlite (default: the "
                         "data folder's runs/)")
    ag.add_argument("--json", metavar="OUT", help="write the report here (default: standard output)")
    ag.add_argument("--calibration", metavar="CAL", help="calibration store folder or file (default: the data "
                                                         "folder's store of the rig; the simulated rig calibrates "
                                                         "what it lacks into it)")
    ag.add_argument("--zoom", type=_positive_float, default=DEFAULT_ZOOM, help="optics zoom factor (default 2)")
    ag.add_argument("--faults", metavar="SPEC",
                    help="fault soak: the simulated controllers drop, garble or refuse replies and lose the line, "
                         "e.g. drop=0.05,garble=0.05,error=0.02,disconnect_every=500 (rates per reply; "
                         "docs/automation.md)")
    add_params_arguments(ag)
    ag.add_argument("--supervised", action="store_true",
                    help="stop before each first motion: accept, reject or override the grasp points on the terminal")
    me = sub.add_parser("measure", help="force tests after each grasp: bond shear or fiber tensile, curves and "
                                         "results into the run folder and the record",
                        description="Each trial is a cycle with its grasp, followed by the test when the grasp "
                                    "held: --sim on freshly generated samples of the simulated rig, --rig P.toml "
                                    "on the sample on a real rig's stage.  --kind implies the mode.")
    add_rig_arguments(me, sim_flag_required=True)
    me.add_argument("--kind", required=True, choices=("bond-shear", "tensile", "bending"),
                    help="bond-shear: N and S hold the primary, W pulls the secondary (bond mode); tensile: N and S "
                         "hold the fiber, S pulls; bending: N and S hold it straight, W's closed jaw pushes its "
                         "middle (dry-fiber mode)")
    me.add_argument("--trials", type=_count, required=True, help="tests to attempt, each with its grasp")
    me.add_argument("--seed", type=_seed, default=0, help="first sample's seed on the simulated rig (default 0)")
    me.add_argument("--run-dir", metavar="DIR", help="where the run folder goes, and the record DIR/record.sqlite "
                                                     "(default: the data folder's runs/)")
    me.add_argument("--json", metavar="OUT", help="write the report here (default: standard output)")
    me.add_argument("--calibration", metavar="CAL", help="calibration store folder or file (default: the data "
                                                         "folder's store of the rig)")
    me.add_argument("--zoom", type=_positive_float, default=DEFAULT_ZOOM, help="optics zoom factor (default 2)")
    me.add_argument("--sample", action="append", default=[], metavar="KEY=VALUE",
                    help="the sample's metadata, stored with every test (repeat it): pulp, treatment, batch, "
                         "conditioning, humidity_percent, temperature_C, notes")
    me.add_argument("--sensor-check", choices=("first", "skip"), default="first",
                    help="first (default, on a rig with a reference force sensor): tare the sensors, check them "
                         "against the reference and measure the rig's compliance before the tests (recorded); "
                         "skip: use the last check kept")
    af = sub.add_parser("autofocus", help="focus sweep on the sample plane at each zoom; kept in its imaging profile")
    th = sub.add_parser("touch-down", help="lower each jaw slowly onto the glass to measure its height (the "
                                           "cycles' heights)")
    for command in (af, th):
        add_rig_arguments(command)
        command.add_argument("--zoom", type=_positive_float, default=DEFAULT_ZOOM,
                             help="the zoom of the calibrations used (default 2)")
        command.add_argument("--calibration", metavar="CAL", help="calibration store folder or file (default: the "
                                                                  "data folder's store of the rig)")
        command.add_argument("--json", metavar="OUT", help="write the results here (default: standard output)")
        add_params_arguments(command)
    af.add_argument("--zooms", type=_positive_float, nargs="+", metavar="Z",
                    help="the zooms to focus at (default: the optics' zoom now); the optics end where they began")
    th.add_argument("--manipulators", metavar="N,S", help="which jaws, comma-separated (default: every calibrated "
                                                         "one)")
    rec = sub.add_parser("record", help="the measurement record: summary statistics, CSV export, outcomes "
                                        "against the grasp rules' margins")
    rec.add_argument("action", choices=("summary", "export", "rules"))
    rec.add_argument("database", metavar="RECORD.sqlite")
    rec.add_argument("--csv", metavar="OUT", help="export: the CSV file to write; rules: also as CSV")
    rec.add_argument("--tests", metavar="DIR", help="export: the force tests too, DIR/tests.csv and each test's "
                                                    "curve as DIR/curves/<run>_<cycle>_<kind>.csv")
    rec.add_argument("--run", type=_run_ref, metavar="RUN", help="only this run: its id, or its run folder's name")
    rec.add_argument("--bins", type=_count, default=5, help="rules: slack bins per rule (default 5)")
    rec.add_argument("--json", metavar="OUT", help="summary, rules: also as JSON")
    rp = sub.add_parser("replay", help="re-make a run's decisions offline from its folder")
    rp.add_argument("folder", metavar="RUN_FOLDER")
    add_params_arguments(rp, "replay every cycle with this preset's tree instead of the one it ran with "
                             "(default: each cycle's own, the run folder's params/<hash>.toml)")
    for command in (an, ev, pa, rc, pr, cal, sc, ss, ag, me, af, th, rec, rp):
        add_data_dir_argument(command)


def add_params_arguments(parser: argparse.ArgumentParser, what: str = "") -> None:
    """``--preset NAME`` and ``--params FILE``: the parameter tree a command runs with."""
    parser.add_argument("--preset", metavar="NAME",
                        help=what or "start from this preset (per fiber type: `fibrobot params --presets` lists them)")
    parser.add_argument("--params", metavar="P.toml",
                        help="parameter file, laid over the preset or the defaults: its fields win, what it leaves "
                             "out is kept (`fibrobot params` prints a template with units and ranges)")


def add_data_dir_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data-dir", metavar="DIR", help="where calibrations, imaging profiles and runs are kept "
                                                          "(default: the user's data folder, or $FIBROBOT_DATA_DIR)")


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


def command_first(argv: list[str], parser: argparse.ArgumentParser, commands) -> list[str]:
    """``argv`` with the options given before the command moved after it:
    ``fibrobot --rig P.toml calibrate`` is ``fibrobot calibrate --rig P.toml``,
    and the command's parser accepts them or names the one it does not know.

    The command is the first word in ``commands`` that is not the value of one
    of ``parser``'s own options (``--rig``, ``--mode``: the application's).
    """
    takes_value = {opt for action in parser._actions if action.nargs != 0 for opt in action.option_strings}
    i = 0
    while i < len(argv):
        word = argv[i]
        if word == "--":
            break
        if word in commands:
            return [word, *argv[:i], *argv[i + 1:]]
        if word in takes_value:
            i += 1  # skip the option's value
        i += 1
    return list(argv)
