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
    p.add_argument("--calibration", metavar="CAL", help="calibration store folder (default: the rig's; the "
                                                        "simulated rig is calibrated on first start)")
    p.add_argument("--screenshot", metavar="PNG", help="save a screenshot after one auto-grasp cycle")
    p.add_argument("--quit-after", type=float, metavar="S", help="close the window after S seconds")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("gui", "--sim"):
        args = gui_parser().parse_args(argv[1:] if argv and argv[0] == "gui" else argv)
        from fibrobot_gui.app import run_app

        return run_app(mode=args.mode, calibration=args.calibration, screenshot=args.screenshot,
                       quit_after_s=args.quit_after)
    from fibrobot_core.cli import main as core_main

    return core_main(argv)


if __name__ == "__main__":
    sys.exit(main())
