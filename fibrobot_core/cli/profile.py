"""``fibrobot profile check P.toml ...``: rig profiles checked offline, with
no hardware: every problem of each, one line each (exit 2), or
``P.toml: ok (N axes, M controllers, K keep-out zones)``.  What only the
hardware can tell (each axis's sensor) ``fibrobot rig-check`` checks."""

from __future__ import annotations

import argparse

from fibrobot_core.cli.common import EXIT_BAD_INPUT, print_error
from fibrobot_core.errors import FibrobotError
from fibrobot_core.hardware.profile import load_profile


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def run_profile(args: argparse.Namespace) -> int:
    status = 0
    for path in args.profiles:
        try:
            profile = load_profile(path)
        except FibrobotError as exc:
            print_error(exc)
            status = EXIT_BAD_INPUT
            continue
        print(f"{path}: ok ({_count(len(profile.axes) + len(profile.end_effectors), 'axis', 'axes')}, "
              f"{_count(len(profile.controllers), 'controller', 'controllers')}, "
              f"{_count(len(profile.keep_out), 'keep-out zone', 'keep-out zones')})")
    return status
