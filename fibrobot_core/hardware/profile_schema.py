"""The strict reading of a rig profile's tables: every key known, every value
of its type, every number finite and in its physical range (with its unit),
and every problem collected, so that one pass reports them all.

:class:`Problems` collects one line per problem, each naming the file and the
field (``P.toml: axes."N.x".speed = 0.0001 µm/s: out of range ...``);
:class:`Table` reads one table of the profile through it.  A value that is
wrong reads as None (the callers skip what depends on it: one mistake, one
line, not a cascade).

The ranges are what the devices can be sent (HARDWARE.md): MCS positions
are signed 32-bit nm, its speeds whole nm/s (micro-degrees/s) from 1 to 1e8
-- 0 would switch speed control off, which is full speed.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from fibrobot_core.errors import ProfileError

# -- the physical ranges --------------------------------------------------------------------------------
LINEAR_RANGE_UM = (-2_147_483.0, 2_147_483.0)  # an MCS position is a signed 32-bit count of nm
ROTARY_RANGE_DEG = (-32_767 * 360.0, 32_767 * 360.0)  # the MCS counts turns from -32768 to 32767
#: closed-loop speeds (SCLS): whole nm/s or micro-degrees/s from 1 to 1e8, in the profile's units
SPEED_RANGE = {"linear": (0.001, 100_000.0), "rotary": (0.000_001, 100.0), "end-effector": (0.001, 100_000.0)}
SPEED_HINT = ("the MCS is sent whole nm/s (micro-degrees/s) from 1 to 100000000; below 1 it would be sent as 0, "
              "which switches its speed control off: full speed")
DEFAULT_SPEED = {"linear": 1000.0, "rotary": 30.0, "end-effector": 500.0}
UNIT = {"linear": "µm", "rotary": "deg", "end-effector": "µm"}
BAUD_RATES = (9600, 19200, 38400, 57600, 115200)
SIM_UNITS = (0, 1, 2)  # the built-in simulator's units: manipulators; grippers and stages; Fibrobot I's voltage
# grippers and stages
MAX_CHANNEL = 99
TIMEOUT_RANGE_S = (0.01, 60.0)
GRIPPER_RANGE_UM = (0.0, 10_000.0)  # jaws, tips and openings: above 0, at most 10 mm
HOLD_MS = (0, 60_000)  # an MCS move's hold time (60000: held until the next command)
TIP_OFFSET_RANGE_UM = (-10_000.0, 10_000.0)
MARKER_GRID = (2, 100)  # rows and columns of the jaw's dot grid
MARKER_SIZE_UM = (0.0, 5_000.0)
NAVITAR_STEPS = (0, 2**31 - 1)
ZOOM_FACTORS = (0.0, 100.0)

MISSING = object()
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def key_path(where: str, key: str | int) -> str:
    """``axes`` + ``N.x`` -> ``axes."N.x"``; ``keep_out`` + 0 -> ``keep_out[0]`` (as TOML spells them)."""
    if isinstance(key, int):
        return f"{where}[{key}]"
    part = key if _BARE_KEY.fullmatch(key) else '"' + key.replace('"', '\\"') + '"'
    return f"{where}.{part}" if where else part


def fmt(value: float) -> str:
    """A number as a line shows it: as written up to 1e8 (2147483, not 2.14748e+06; 0.0001), else
    short (1e+12, 1e-06, nan, inf)."""
    if isinstance(value, float) and math.isfinite(value):
        if value.is_integer() and abs(value) < 1e8:
            return str(int(value))
        if 1e-4 <= abs(value) < 1e8:
            return repr(value)
    elif isinstance(value, int) and abs(value) < 10**8:
        return str(value)
    return f"{value:.7g}"


def kind_of(value: object) -> str:
    """What a TOML value is, in words."""
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, int):
        return "a whole number"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return "a date/time"


def show(value: object) -> str:
    """A value as the line quoting it shows it: 0.0001, nan, '115200', true, [500, -500], a table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return fmt(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(show(v) for v in value[:8]) + (", ..." if len(value) > 8 else "") + "]"
    if isinstance(value, dict):
        return "{...}"
    return str(value)


def is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def nearest(name: str, known: Iterable[str]) -> str | None:
    """The known name ``name`` was probably meant to be (case first, then spelling), or None."""
    folded = {k.casefold(): k for k in known}
    if name.casefold() in folded:
        return folded[name.casefold()]
    match = difflib.get_close_matches(name.casefold(), list(folded), n=1, cutoff=0.6)
    return folded[match[0]] if match else None


def did_you_mean(name: str, known: Iterable[str]) -> str:
    near = nearest(name, known)
    return f" (did you mean {near!r}?)" if near is not None and near != name else ""


class Problems:
    """The problems of one profile, one line each, in the order found."""

    def __init__(self, source: str):
        self.source = source
        self.lines: list[str] = []

    def add(self, where: str, text: str) -> None:
        self.lines.append(f"{self.source}: {where}: {text}" if where else f"{self.source}: {text}")

    def value(self, where: str, value: object, text: str, unit: str = "") -> None:
        """A problem with a value: ``where = value unit: text``."""
        shown = show(value) + (f" {unit}" if unit and is_number(value) else "")
        self.add("", f"{where} = {shown}: {text}")

    def raise_if_any(self) -> None:
        if self.lines:
            raise ProfileError(self.lines)


@dataclass
class Table:
    """One table of a profile (``where``: its path, "" for the top) read through ``problems``.

    Unknown keys are reported with the nearest known one; each reader returns
    the value checked, its default when the key is absent, or None when it is
    wrong (the problem is then recorded)."""

    value: object
    where: str
    problems: Problems
    known: tuple[str, ...]
    what: str = "key"

    def __post_init__(self):
        self.ok = isinstance(self.value, dict)
        if not self.ok:
            self.problems.add(self.where, f"expected a table, got {kind_of(self.value)}")
        self.data: dict = self.value if self.ok else {}
        for key in self.data:
            if key not in self.known:
                self.problems.add(self.where or "", f"unknown {self.what} {key!r}{did_you_mean(key, self.known)}; "
                                                    f"known: {', '.join(sorted(self.known))}")

    def path(self, key: str | int) -> str:
        return key_path(self.where, key)

    def has(self, key: str) -> bool:
        return key in self.data

    def absent(self, key: str, default, unit: str = ""):
        """What a key not in the table reads as: its default, or None and "missing" recorded."""
        if default is MISSING:
            if not self.ok:
                return None  # the table itself is wrong: one line says so
            self.problems.add(self.where, f"missing {key!r}" + (f" ({unit})" if unit else ""))
            return None
        return default

    def text(self, key: str, default=MISSING, *, allowed: tuple[str, ...] = (), nonempty: bool | str = False):
        """A string (``allowed``: one of these; ``nonempty``: not blank -- a string says what to give)."""
        if key not in self.data:
            return self.absent(key, default)
        value, where = self.data[key], self.path(key)
        if not isinstance(value, str):
            self.problems.value(where, value, f"expected a string, got {kind_of(value)}")
            return None
        if allowed and value not in allowed:
            self.problems.value(where, value, f"allowed {', '.join(allowed)}{did_you_mean(value, allowed)}")
            return None
        if nonempty and not value.strip():
            self.problems.value(where, value, f"empty; give {nonempty if isinstance(nonempty, str) else 'a value'}")
            return None
        return value

    def flag(self, key: str, default: bool) -> bool | None:
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            self.problems.value(self.path(key), value, f"expected true or false, got {kind_of(value)}")
            return None
        return value

    def number(self, key: str, default=MISSING, **check):
        """A number checked by :func:`check_number`; the default when absent."""
        if key not in self.data:
            return self.absent(key, default, check.get("unit", ""))
        return check_number(self.problems, self.path(key), self.data[key], **check)

    def vector(self, key: str, n: int, default=MISSING, **check):
        """A list of ``n`` numbers (``[x, y, z]`` for 3), each checked by :func:`check_number`."""
        if key not in self.data:
            return self.absent(key, default, check.get("unit", ""))
        return check_vector(self.problems, self.path(key), self.data[key], n, **check)


def check_number(problems: Problems, where: str, value: object, *, between: tuple[float, float], unit: str = "",
                 whole: bool = False, above: bool = False, hint: str = "", choices: tuple = ()):
    """``value`` as a float (or int, ``whole``) in ``between`` (``above``: the low end excluded), or
    one of ``choices``; else None and the problem recorded."""
    expected = "a whole number" if whole else "a number"
    if not is_number(value):
        problems.value(where, value, f"expected {expected}" + (f" ({unit})" if unit else "")
                       + f", got {kind_of(value)}")
        return None
    lo, hi = between
    span = f"above {fmt(lo)}, at most {fmt(hi)}" if above else f"{fmt(lo)} .. {fmt(hi)}"
    span += f" {unit}" if unit else ""
    if not math.isfinite(value):
        problems.value(where, value, f"not a finite number; give {span}", unit)
        return None
    if whole and value != int(value):
        problems.value(where, value, f"expected {expected}, got a number with a fraction", unit)
        return None
    if choices and value not in choices:
        allowed = ", ".join(fmt(c) for c in choices) + (f" {unit}" if unit else "")
        problems.value(where, value, f"must be one of {allowed}", unit)
        return None
    if value < lo or value > hi or (above and value <= lo):
        problems.value(where, value, f"out of range{':' if above else ''} {span}" + (f" ({hint})" if hint else ""),
                       unit)
        return None
    return int(value) if whole else float(value)


def check_vector(problems: Problems, where: str, value: object, n: int, *, unit: str = "", **check):
    shape = "[x, y, z]" if n == 3 else "[low, high]" if n == 2 else f"a list of {n} numbers"
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} values" if isinstance(value, list) else kind_of(value)
        problems.value(where, value, f"expected {shape}" + (f" in {unit}" if unit else "") + f", got {got}")
        return None
    out = [check_number(problems, key_path(where, i), v, unit=unit, **check) for i, v in enumerate(value)]
    return None if any(v is None for v in out) else tuple(out)


def check_list(problems: Problems, where: str, value: object, what: str) -> list | None:
    """``value`` must be a list (``what``: how the profile spells its entries, e.g. "[[controllers]] tables")."""
    if not isinstance(value, list):
        problems.value(where, value, f"expected a list of {what}, got {kind_of(value)}")
        return None
    return value
