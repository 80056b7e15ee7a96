"""The ``fibrobot`` command: the operator application when no command (or
``gui``, or ``--sim``) is given, else the headless commands of
:mod:`fibrobot_core.cli` (which knows nothing of the GUI)."""

from __future__ import annotations

import argparse
import sys


def gui_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fibrobot gui", description="the Fibrobot operator application")
    p.add_argument("--sim", action="store_true", help="on the simulated rig (the default)")
    p.add_argument("--mode", choices=("wet", "dry-fiber", "bond"), default="dry-fiber",
                   help="wet: Fibrobot I; dry-fiber, bond: Fibrobot II (default dry-fiber)")
    p.add_argument("--rig", metavar="P.toml", help="rig profile (default: the mode's simulated rig)")
    p.add_argument("--calibration", metavar="CAL", help="calibration store folder (default: the rig's; the "
                                                        "simulated rig is calibrated on first start)")
    p.add_argument("--screenshot", metavar="PNG", help="save the window as PNG and quit (with --after-s, --demo)")
    p.add_argument("--after-s", type=float, metavar="S", help="with --screenshot: after S seconds of running "
                                                              "(default: at the demo's moment, or 5 s)")
    p.add_argument("--demo", choices=("grasp", "calibration"),
                   help="grasp: start an auto-grasp (shot as the jaws close on the fiber); calibration: run "
                        "the calibration wizard to its results page (the wizard is shot)")
    p.add_argument("--fast-sim", action="store_true",
                   help="the simulated rig's motion as fast as the computation goes (default: as long as on "
                        "the rig, once the rig is prepared)")
    p.add_argument("--quit-after", type=float, metavar="S", help="close the window after S seconds")
    p.add_argument("--data-dir", metavar="DIR", help="where calibrations, imaging profiles and runs are kept "
                                                     "(default: the user's data folder, or $FIBROBOT_DATA_DIR)")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    core_options = ("-h", "--help", "--version")
    if not argv or argv[0] == "gui" or (argv[0].startswith("-") and argv[0] not in core_options):
        parser = gui_parser()
        args = parser.parse_args(argv[1:] if argv and argv[0] == "gui" else argv)
        if (args.after_s is not None or args.demo) and not args.screenshot:
            parser.error("--after-s and --demo go with --screenshot PNG")
        if args.after_s is not None and args.after_s <= 0:
            parser.error(f"--after-s must be a positive number of seconds, got {args.after_s:g}")
        from fibrobot_gui.app import run_app

        return run_app(mode=args.mode, calibration=args.calibration, screenshot=args.screenshot,
                       quit_after_s=args.quit_after, after_s=args.after_s, demo=args.demo, rig=args.rig,
                       fast_sim=args.fast_sim, data_dir=args.data_dir)
    from fibrobot_core.cli import main as core_main

    return core_main(argv)


if __name__ == "__main__":
    sys.exit(main())
