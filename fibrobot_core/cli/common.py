"""What the commands share: how they report trouble, and the one table of
exit statuses every command uses (docs/cli.md, "Errors and exit statuses",
says which command gives which, and when).
"""

from __future__ import annotations

import os
import sys
from enum import IntEnum
from pathlib import Path

from fibrobot_core.errors import DeviceError, FibrobotError
from fibrobot_core.files import write_text_atomically


class Exit(IntEnum):
    """The exit statuses of every ``fibrobot`` command."""

    DONE = 0  #: done: what was asked for was made
    NOT_MET = 1  #: it ran, but the goal was not met: no picture saved, a replay that differs, nothing to replay
    BAD_INPUT = 2  #: bad input: an option, a file, a profile, a path that cannot be written (one line says which)
    DEVICE_FAULT = 3  #: a device could not be opened, or failed while the command ran
    INTERRUPTED = 130  #: stopped by the operator (Ctrl-C), 128 + SIGINT as shells count it


EXIT_BAD_INPUT = Exit.BAD_INPUT
EXIT_CANCELLED = Exit.INTERRUPTED


def exit_status(error: BaseException) -> Exit:
    """The status a command ends with when ``error`` ends it."""
    if isinstance(error, KeyboardInterrupt):
        return Exit.INTERRUPTED
    if isinstance(error, DeviceError):
        return Exit.DEVICE_FAULT
    return Exit.BAD_INPUT


def print_error(message: str) -> None:
    """``fibrobot: error: <message>`` on standard error, each line of a message of several (a
    profile's problems) so prefixed."""
    for line in str(message).splitlines() or [""]:
        print(f"fibrobot: error: {line}", file=sys.stderr)


def print_warning(message: str) -> None:
    print(f"fibrobot: warning: {message}", file=sys.stderr)


def fail(message: object, status: Exit | None = None) -> int:
    """Report ``message`` (text, or an exception) as an error; returns ``status``,
    by default the one of the exception (:func:`exit_status`), else :data:`Exit.BAD_INPUT`."""
    print_error(str(message))
    if status is not None:
        return status
    return exit_status(message) if isinstance(message, BaseException) else Exit.BAD_INPUT


def check_output_file(path: str | None, option: str) -> str | None:
    """Why ``path`` (the value of ``option``) cannot take an output file, or None
    when it can (or was not given): asked before a command does its work, so that a
    report is never lost at the end of a long run."""
    if not path:
        return None
    p = Path(path)
    if p.is_dir() or p.name in ("", ".", ".."):
        return f"{option} {path} is a folder; give a file name (e.g. {p / 'report.json'})"
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{option} {path}: {parent} is a file, not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{option} {path}: the folder {parent} cannot be written"
    return None


def one_line_error(name: str, exc: Exception) -> str:
    """What went wrong with one input file, in one line for the operator."""
    if isinstance(exc, FibrobotError):
        return str(exc)
    if isinstance(exc, MemoryError):
        return f"{name}: not enough memory to analyse this image"
    if isinstance(exc, OSError):
        return f"{name}: {exc.strerror or exc}"
    # anything else is a bug: keep the batch going and say so
    return f"{name}: internal error ({type(exc).__name__}: {exc}); please report it"


def write_results(text: str, json_path: str | None, status: int) -> int:
    """The results to ``--json``'s file (atomically) or to standard output; a file that cannot be
    written is said, and the results follow on standard output instead (nothing lost)."""
    if json_path:
        try:
            write_text_atomically(Path(json_path), text)
        except OSError as exc:
            print_error(f"cannot write {json_path}: {exc.strerror or exc}; the results follow on standard output")
            sys.stdout.write(text + "\n")  # do not lose the results
            return Exit.BAD_INPUT
        return status
    sys.stdout.write(text + "\n")
    return status
