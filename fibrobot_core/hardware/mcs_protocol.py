"""SmarAct MCS (first generation) ASCII protocol: formatting and parsing.

Pure functions, no I/O (HARDWARE.md section 1).  A command is ``:`` + an
upper-case name + comma-separated signed decimal parameters + LF; replies use
the same format.  ``:E<channel>,<code>`` is an error, or with code 0 an
acknowledgement.  Replies are parsed by the command that was sent, never by
guessing from the reply (system replies such as ``:N9`` carry no channel,
channel replies such as ``:P0,123`` do).
"""

from __future__ import annotations

import re

from fibrobot_core.errors import ControllerError, ProtocolError

#: Error codes (ALBA ERROR_CODES, BLISS SmarActError).
ERROR_NAMES: dict[int, str] = {
    1: "syntax error", 2: "invalid command", 3: "overflow", 4: "parse error", 5: "too few parameters",
    6: "too many parameters", 7: "invalid parameter", 8: "wrong mode", 129: "no sensor present",
    140: "sensor disabled", 141: "command overridden", 142: "end stop reached", 143: "wrong sensor type",
    144: "could not find reference mark", 145: "wrong end effector type", 146: "movement locked",
    147: "range limit reached", 148: "physical position unknown", 150: "command not processable",
    151: "waiting for trigger", 152: "command not triggerable", 153: "command queue full",
    154: "invalid component", 155: "invalid sub component", 156: "invalid property", 157: "permission denied",
    159: "power amplifier disabled",
}

#: Status codes of GS.
STATUS_NAMES: dict[int, str] = {
    0: "stopped", 1: "stepping", 2: "scanning", 3: "holding", 4: "targeting", 5: "move delay",
    6: "calibrating", 7: "finding reference", 8: "opening", 9: "locked",
}
MOVING_STATUS = frozenset({1, 2, 4, 5, 6, 7})

#: Sensor types of GST (the SmarAct MCS SDK's SA_<name>_SENSOR_TYPE codes) -> (name, kind).  The kind
#: follows the positioner family: S, SP, SC, M, L... are linear, SR, MR, RA, RB, LR... rotary [V: the SDK's
#: names, EPICS/ALBA for S and SR]; goniometers (G...) and the types not listed are neither, as far as
#: Fibrobot drives them (closed-loop MPA in nm or MAA in micro-degrees) [I].
NO_SENSOR_TYPE = 0
SENSOR_TYPES: dict[int, tuple[str, str | None]] = {
    0: ("none", None), 1: ("S", "linear"), 2: ("SR", "rotary"), 3: ("ML", "linear"), 4: ("MR", "rotary"),
    5: ("SP", "linear"), 6: ("SC", "linear"), 7: ("M25", "linear"), 8: ("SR20", "rotary"), 9: ("M", "linear"),
    10: ("GC", None), 11: ("GD", None), 12: ("GE", None), 13: ("RA", "rotary"), 14: ("GF", None),
    15: ("RB", "rotary"), 16: ("G605S", None), 17: ("G775S", None), 18: ("SC500", "linear"), 19: ("G955S", None),
    20: ("SR77", "rotary"), 21: ("SD", "linear"), 22: ("R20ME", "rotary"), 23: ("SR2", "rotary"),
    24: ("SCD", "linear"), 25: ("SRC", "rotary"), 26: ("SR36M", "rotary"), 27: ("SR36ME", "rotary"),
    28: ("SR50M", "rotary"), 29: ("SR50ME", "rotary"), 32: ("MD", "linear"), 35: ("SCT", "linear"),
    36: ("SR77T", "rotary"), 37: ("SR120", "rotary"), 38: ("LC", "linear"), 39: ("LR", "rotary"),
    40: ("LCD", "linear"), 41: ("L", "linear"), 42: ("LD", "linear"), 43: ("LE", "linear"), 44: ("LED", "linear"),
}


def sensor_kind(code: int | None) -> str | None:
    """"linear" or "rotary" for a GST sensor type; None for no sensor, a goniometer or a type not known."""
    return SENSOR_TYPES.get(code, ("", None))[1] if code is not None else None


def sensor_name(code: int | None) -> str:
    """``1 (S, linear)``, ``10 (GC, goniometer)``, ``0 (none)``, ``99 (unknown)``: for messages."""
    if code is None:
        return "none"
    name, kind = SENSOR_TYPES.get(code, ("unknown", None))
    if kind is None and name.startswith("G"):
        kind = "goniometer"
    return f"{code} ({name}" + (f", {kind})" if kind else ")")

#: Reply tags of the queries: command -> (tag, whether the first value is the channel)
QUERY_REPLIES: dict[str, tuple[str, bool]] = {
    "GNC": ("N", False), "GSI": ("ID", False), "GIV": ("IV", False), "GSE": ("SE", False),
    "GST": ("ST", True), "GP": ("P", True), "GA": ("A", True), "GS": ("S", True), "GPPK": ("PPK", True),
    "GCLS": ("CLS", True), "GCLA": ("CLA", True), "GPL": ("PL", True), "GSD": ("SD", True),
    "GCT": ("CT", True), "GGO": ("GO", True),  # channel type; an end effector's gripper opening [tags: I]
    "GF": ("F", True),  # the force an end effector's sensor measures, 1/10 µN [the tag: I]
}

#: Channel types of GCT [V: ALBA's client, the SDK's SA_*_CHANNEL_TYPE].
POSITIONER_CHANNEL, END_EFFECTOR_CHANNEL = 0, 1
#: An end effector's gripper opening (MGOA/MGOR/GGO), in 1/100 V, and its speed, 1/100 V per s
#: [V: ALBA's client's ranges; the units its docstrings give].
GRIPPER_VALUE_RANGE = (0, 22_500)
GRIPPER_SPEED_RANGE = (1, 225_000)

_LINE = re.compile(rb"^:([A-Z]+)(-?\d+(?:,-?\d+)*)?$")


def format_command(name: str, *params: int) -> bytes:
    """``format_command("MPA", 0, 5000, 0) == b":MPA0,5000,0\\n"``."""
    if not re.fullmatch(r"[A-Z]+", name):
        raise ValueError(f"not an MCS command name: {name!r}")
    values = []
    for p in params:
        if isinstance(p, bool) or int(p) != p:
            raise ValueError(f"MCS parameters are whole numbers, got {p!r} for {name}")
        values.append(str(int(p)))
    return (":" + name + ",".join(values) + "\n").encode("ascii")


def split_line(line: bytes) -> tuple[str, tuple[int, ...]]:
    """A reply line (with or without its LF) -> (tag, values).  Raises
    :class:`ProtocolError` for anything that is not a well-formed line."""
    raw = line.rstrip(b"\r\n")
    m = _LINE.match(raw)
    if not m:
        raise ProtocolError(f"garbled reply {line!r}: not ':NAME[value,...]'")
    values = tuple(int(v) for v in m.group(2).split(b",")) if m.group(2) else ()
    return m.group(1).decode(), values


def check_ack(line: bytes, command: str, channel: int | None) -> None:
    """A set or move command's reply must be ``:E<channel>,0``."""
    tag, values = split_line(line)
    if tag != "E" or len(values) != 2:
        raise ProtocolError(f"expected an acknowledgement for {command!r}, got {line!r}")
    ch, code = values
    if code != 0:
        raise ControllerError(ch, code, ERROR_NAMES.get(code, "unknown error"), command)
    if channel is not None and ch not in (channel, -1):
        raise ProtocolError(f"acknowledgement for channel {ch}, but {command!r} was for channel {channel}")


def parse_query(line: bytes, command: str, channel: int | None) -> tuple[int, ...]:
    """The values of a query's reply (without the channel)."""
    tag, values = split_line(line)
    if tag == "E" and len(values) == 2:
        ch, code = values
        if code != 0:
            raise ControllerError(ch, code, ERROR_NAMES.get(code, "unknown error"), command)
        raise ProtocolError(f"{command!r} got an acknowledgement instead of data")
    expected, has_channel = QUERY_REPLIES[command]
    if tag != expected:
        raise ProtocolError(f"{command!r} expects a ':{expected}' reply, got {line!r}")
    if has_channel:
        if not values or values[0] != channel:
            raise ProtocolError(f"{command!r} for channel {channel} got a reply for another channel: {line!r}")
        return values[1:]
    return values
