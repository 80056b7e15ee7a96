"""The ``fibrobot`` command: the operator application when no command is
given (or ``gui``), else the headless commands of :mod:`fibrobot_core.cli`
(which knows nothing of the GUI), under one parser whose help names them all.

Options before a command go with it (``fibrobot --rig P.toml calibrate`` is
``fibrobot calibrate --rig P.toml``); an option the command does not have is
named by the command's parser.
"""

from __future__ import annotations

import argparse
import sys

from fibrobot_core.cli import main as core_main
from fibrobot_core.cli.parser import (
    COMMANDS,
    add_commands,
    add_data_dir_argument,
    add_params_arguments,
    command_first,
    new_parser,
)

DESCRIPTION = ("Fibrobot operator software: the operator application (fibrobot [OPTIONS], or fibrobot gui "
               "[OPTIONS]) and the headless commands (fibrobot COMMAND [OPTIONS]).")


def add_gui_arguments(p) -> None:
    """The application's options (on the top-level parser and on ``gui``)."""
    p.add_argument("--sim", action="store_true", help="on the simulated rig (the default)")
    p.add_argument("--mode", choices=("wet", "dry-fiber", "bond"), default="dry-fiber",
                   help="wet: Fibrobot I; dry-fiber, bond: Fibrobot II (default dry-fiber)")
    p.add_argument("--rig", metavar="P.toml", help="rig profile (default: the mode's simulated rig)")
    p.add_argument("--calibration", metavar="CAL", help="calibration store folder (default: the rig's; the "
                                                        "simulated rig is calibrated on first start)")
    p.add_argument("--screenshot", metavar="PNG", help="save the window as PNG and quit (with --after-s, --demo)")
    p.add_argument("--after-s", type=float, metavar="S", help="with --screenshot: after S seconds of running "
                                                              "(default: at the demo's moment, or 5 s)")
    p.add_argument("--demo", choices=("grasp", "detect", "calibration"),
                   help="grasp: start an auto-grasp (shot as the jaws close on the fiber); detect: Detect once "
                        "(shot with what it found); calibration: run the calibration wizard to its results page "
                        "(the wizard is shot)")
    p.add_argument("--window-size", metavar="WxH", help="the window's size in pixels, e.g. 1280x800 (default: "
                                                        "the remembered layout's, or 1600x1000)")
    p.add_argument("--fast-sim", action="store_true",
                   help="the simulated rig's motion as fast as the computation goes (default: as long as on "
                        "the rig, once the rig is prepared)")
    p.add_argument("--bring-up", action="store_true",
                   help="the simulated rig left as it powered up: unreferenced, nothing calibrated on first use, so "
                        "that it is brought up as a real rig is (Rig > Reference, Calibrate, ...)")
    p.add_argument("--quit-after", type=float, metavar="S", help="close the window after S seconds")
    add_params_arguments(p, "the parameter tree the station starts with: this preset (the parameters panel "
                            "changes it later)")
    add_data_dir_argument(p)


def build_parser() -> argparse.ArgumentParser:
    parser = new_parser(DESCRIPTION, epilog="fibrobot COMMAND --help lists a command's options.")
    add_gui_arguments(parser.add_argument_group("the operator application (no command, or gui)"))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    add_gui_arguments(sub.add_parser("gui", help="the operator application (the default: fibrobot with no command)",
                                     description="the Fibrobot operator application"))
    add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = command_first(list(sys.argv[1:] if argv is None else argv), parser, {"gui", *COMMANDS})
    if argv and argv[0] in COMMANDS:
        return core_main(argv)
    args = parser.parse_args(argv)
    if (args.after_s is not None or args.demo) and not args.screenshot:
        parser.error("--after-s and --demo go with --screenshot PNG")
    if args.after_s is not None and args.after_s <= 0:
        parser.error(f"--after-s must be a positive number of seconds, got {args.after_s:g}")
    size = None
    if args.window_size is not None:
        try:
            size = tuple(int(x) for x in args.window_size.lower().split("x"))
        except ValueError:
            size = ()
        if len(size) != 2 or min(size) < 200:
            parser.error(f"--window-size is WIDTHxHEIGHT in pixels (each at least 200), e.g. 1280x800; "
                         f"got {args.window_size}")
    run_params = None
    if args.preset or args.params:
        from fibrobot_core.cli.params import params_from_args
        from fibrobot_core.errors import FibrobotError

        try:
            run_params = params_from_args(args)
        except FibrobotError as exc:
            parser.error(str(exc))
    from fibrobot_gui.app import run_app  # Qt, pyqtgraph and VTK load only for the application

    return run_app(mode=args.mode, calibration=args.calibration, screenshot=args.screenshot,
                   quit_after_s=args.quit_after, after_s=args.after_s, demo=args.demo, rig=args.rig,
                   fast_sim=args.fast_sim, data_dir=args.data_dir, window_size=size, bring_up=args.bring_up,
                   run_params=run_params)


if __name__ == "__main__":
    sys.exit(main())
