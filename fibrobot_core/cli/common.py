"""What the commands share: how they report trouble.

Exit status: 0 done, 2 bad input or device trouble (:data:`EXIT_BAD_INPUT`),
130 cancelled.
"""

from __future__ import annotations

import sys

from fibrobot_core.errors import FibrobotError

EXIT_BAD_INPUT = 2
EXIT_CANCELLED = 130


def print_error(message: str) -> None:
    """``fibrobot: error: <message>`` on standard error, each line of a message of several (a
    profile's problems) so prefixed."""
    for line in str(message).splitlines() or [""]:
        print(f"fibrobot: error: {line}", file=sys.stderr)


def print_warning(message: str) -> None:
    print(f"fibrobot: warning: {message}", file=sys.stderr)


def fail(message: object) -> int:
    """Report ``message`` (text, or an exception) as an error; returns :data:`EXIT_BAD_INPUT`."""
    print_error(str(message))
    return EXIT_BAD_INPUT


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
