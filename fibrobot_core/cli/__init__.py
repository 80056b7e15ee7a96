"""The headless ``fibrobot`` commands (the application's ``fibrobot``,
:mod:`fibrobot_gui.cli`, runs them too; this package knows nothing of the GUI).

Commands (``fibrobot COMMAND --help`` lists each one's options):
  analyze    2D analysis of image files (or 3D of stereo pairs) -> JSON and overlay PNGs
  evaluate   compare wet-mode grasp choices with an operator's CSV
  params     print every parameter with its default, unit and range (TOML)
  rig-check  connect every device of a rig profile and print its state
  profile    check rig profiles offline: every problem, one line each
  calibrate  calibrate the cameras against each manipulator (DLT, validation, store)
  sim-scene  render a generated scene on the simulated rig: views + ground truth
  sim-serve  serve a simulated SmarAct MCS controller unit over TCP (127.0.0.1)
  autograsp  a grasp session on the sample on the stage (a real rig or --sim), or simulated trials
  measure    force tests after each grasp (bond shear, fiber tensile): curves and results in the record
  record     the measurement record: summary statistics or CSV export
  replay     re-make a run's decisions offline from its folder

One module per command group: :mod:`.parser` (the options), :mod:`.common`
(errors and the exit statuses, :class:`~.common.Exit`), :mod:`.images` (with
:mod:`.batch`: analyze's images in one process or several),
:mod:`.stereo`, :mod:`.rig`, :mod:`.profile`, :mod:`.calibrate`, :mod:`.sim`,
:mod:`.automation`, :mod:`.record`.
"""

from __future__ import annotations

import importlib
import os
import sys

from fibrobot_core.cli.common import fail
from fibrobot_core.cli.parser import COMMANDS, build_parser, command_first
from fibrobot_core.errors import FibrobotError


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit status (:class:`~fibrobot_core.cli.common.Exit`)."""
    if hasattr(sys.stdout, "reconfigure"):  # a file name that is not UTF-8, printed, is escaped, never a crash
        sys.stdout.reconfigure(errors="backslashreplace")
    try:
        return _run(list(sys.argv[1:] if argv is None else argv))
    except FibrobotError as exc:  # a refusal no command caught itself: still one line, and its status
        return fail(exc)
    except OSError as exc:  # a file that could not be written or read (a full disk, no permission)
        return fail(f"{exc.filename + ': ' if isinstance(exc.filename, str) else ''}{exc.strerror or exc}")
    except BrokenPipeError:  # the output went to `head` or a closed pipe: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _run(argv: list[str]) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(command_first(argv, parser, COMMANDS))
    if args.command is None:
        if unknown:
            return fail(f"unrecognized arguments: {' '.join(unknown)} (fibrobot --help lists the commands)")
        parser.print_help()
        return 0
    if unknown:
        return fail(f"{args.command} does not take {' '.join(unknown)} "
                    f"(fibrobot {args.command} --help lists its options)")
    return run_command(args)


def run_command(args) -> int:
    """Run the parsed command ``args.command``.  Its module is imported now, not
    at start-up: ``fibrobot --help`` and the application's start do not load the
    analysis's compiled kernels, OpenCV or the simulator for nothing."""
    module = importlib.import_module(f"{__name__}.{COMMANDS[args.command]}")
    return getattr(module, "run_" + args.command.replace("-", "_"))(args)
