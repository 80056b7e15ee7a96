"""The ``[lights]`` tables of a rig profile: which driver each light has and
the driver's own keys, read strictly like the rest of the profile
(:mod:`.profile_schema`).

Two lights, ``[lights.backlight]`` (the polarized backlight) and
``[lights.calibration]`` (the light that shows the jaws' markers), each with
``driver``:

- ``"serial-ascii"``: an LED controller speaking a line protocol on a serial
  port; the commands are templates in the profile (``set = "bp {channel}
  {level}"``), so that any such controller (Thorlabs DC4100/LEDD, CoolLED,
  Mightex ...) is a profile change;
- ``"nidaqmx"``: an analog output of an NI DAQ device driving the LED
  driver's modulation input, percent to volts linearly;
- ``"none"`` (a light the profile does not give): no driver, the operator
  sets the light by hand and the rig only remembers what it was asked.

``url = "sim"`` (serial) or ``device = "sim"`` (NI-DAQmx) is the built-in
simulator's device.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass

from fibrobot_core.hardware.profile_checks import port_of
from fibrobot_core.hardware.profile_schema import (
    BAUD_RATES,
    TIMEOUT_RANGE_S,
    Problems,
    Table,
    check_list,
    fmt,
    key_path,
    kind_of,
    show,
)

SIMULATED = "sim"
LIGHTS = {"backlight": "backlight", "calibration": "calibration light"}  # profile key -> the light's name
DRIVERS = ("serial-ascii", "nidaqmx", "none")
LINE_ENDINGS = ("\r\n", "\n", "\r")
LEVEL_MAX_RANGE = (0.0, 1_000_000.0)
VOLTS_RANGE = (-10.0, 10.0)  # an NI DAQ's analog outputs (the widest range of the common boards)
MAX_CHANNEL_NUMBER = 999
SERIAL_KEYS = ("driver", "url", "baudrate", "timeout_s", "line_ending", "channel", "init", "set", "get", "reply",
               "ack", "on", "off", "error_query", "no_error", "level_max", "level_step")
NIDAQMX_KEYS = ("driver", "device", "channel", "min_volts", "max_volts")


@dataclass(frozen=True)
class SerialLightSpec:
    """A light on a serial ASCII LED controller.  Templates take ``{channel}`` and (``set``)
    ``{level}``, with Python's format specs (``{level:03d}``); ``reply`` and ``ack`` are regular
    expressions (``{channel}`` in them is the channel, literally), ``reply`` with a group
    ``(?P<level>...)``; "" means the device sends nothing (``ack``) or cannot be asked (``get``,
    ``error_query``, ``on``, ``off``)."""

    name: str
    url: str
    channel: str | int
    set: str
    get: str = ""
    reply: str = r"(?P<level>[-+]?[0-9]*\.?[0-9]+)"
    ack: str = ""
    on: str = ""
    off: str = ""
    init: tuple[str, ...] = ()
    error_query: str = ""
    no_error: str = ""
    level_max: float = 100.0
    level_step: float = 1.0
    line_ending: str = "\r\n"
    baudrate: int = 115200
    timeout_s: float = 0.5
    driver: str = "serial-ascii"

    @property
    def simulated(self) -> bool:
        return self.url == SIMULATED


@dataclass(frozen=True)
class NidaqLightSpec:
    """A light on an analog output of an NI DAQ: ``device``/``channel`` (``Dev1``/``ao0``), the volts
    at 0 % and at 100 %."""

    name: str
    device: str
    channel: str
    min_volts: float = 0.0
    max_volts: float = 5.0
    driver: str = "nidaqmx"

    @property
    def physical_channel(self) -> str:
        return f"{self.device}/{self.channel}"

    @property
    def simulated(self) -> bool:
        return self.device == SIMULATED


def read_lights(value: object, problems: Problems) -> dict:
    """``[lights]``: profile key -> its spec (a light the profile leaves out, or gives ``driver =
    "none"``, is absent: not driven)."""
    if value is None:
        return {}
    t = Table(value, "lights", problems, tuple(LIGHTS), what="light")
    out = {}
    for key, raw in t.data.items():
        if key not in LIGHTS:
            continue
        where = key_path("lights", key)
        if not isinstance(raw, dict):
            problems.add(where, f"expected a table, got {kind_of(raw)}")
            continue
        driver = raw.get("driver")
        if driver not in DRIVERS:
            got = "missing" if driver is None else f"= {show(driver)}"
            problems.add(where, f"driver {got}: give one of {', '.join(repr(d) for d in DRIVERS)}")
            continue
        if driver == "serial-ascii":
            spec = _serial(Table(raw, where, problems, SERIAL_KEYS), LIGHTS[key])
        elif driver == "nidaqmx":
            spec = _nidaqmx(Table(raw, where, problems, NIDAQMX_KEYS), LIGHTS[key])
        else:
            Table(raw, where, problems, ("driver",))
            continue
        if spec is not None:
            out[key] = spec
    return out


def _serial(t: Table, name: str) -> SerialLightSpec | None:
    p = t.problems
    channel = _channel(t)
    values = {
        "url": t.text("url", nonempty='a serial port (/dev/ttyUSB0, COM4), socket://host:port or "sim"'),
        "baudrate": t.number("baudrate", 115200, between=(min(BAUD_RATES), max(BAUD_RATES)), whole=True,
                             unit="baud", choices=BAUD_RATES),
        "timeout_s": t.number("timeout_s", 0.5, between=TIMEOUT_RANGE_S, unit="s"),
        "line_ending": t.text("line_ending", "\r\n", allowed=LINE_ENDINGS),
        "level_max": t.number("level_max", 100.0, between=LEVEL_MAX_RANGE, above=True),
    }
    step = t.number("level_step", 1.0, between=LEVEL_MAX_RANGE, above=True)
    if step is not None and values["level_max"] is not None and step > values["level_max"]:
        p.value(t.path("level_step"), step, f"above level_max ({fmt(values['level_max'])}): one step would be "
                                            "the whole range")
        step = None
    values["level_step"] = step
    for key, level in (("set", True), ("get", False), ("on", False), ("off", False), ("error_query", False)):
        values[key] = _template(t, key, channel, level=level, required=key == "set")
    commands = [] if not t.has("init") else check_list(p, t.path("init"), t.data["init"], "command strings")
    init = []
    for i, cmd in enumerate(commands or []):
        init.append(_template_value(p, key_path(t.path("init"), i), cmd, channel, level=False))
    values["init"] = tuple(init) if commands is not None and None not in init else None
    values["reply"] = _pattern(t, "reply", SerialLightSpec.reply, channel, group="level")
    values["ack"] = _pattern(t, "ack", "", channel)
    values["no_error"] = _pattern(t, "no_error", "", channel)
    if values["get"] == "" and t.has("reply"):
        p.add(t.where, "reply is given but get is not: give get (the query of the level) or leave reply out")
    if (values["error_query"] == "") != (values["no_error"] == ""):
        p.add(t.where, "error_query and no_error go together: the query of the device's error, and the pattern "
                       "of its reply when there is none")
    if channel is None or any(v is None for v in values.values()) or not t.ok:
        return None
    return SerialLightSpec(name=name, channel=channel, **values)


def _channel(t: Table) -> str | int | None:
    if not t.has("channel"):
        return _missing(t, "channel")
    value = t.data["channel"]
    if isinstance(value, bool) or not isinstance(value, (int, str)) or (isinstance(value, str) and not value.strip()):
        t.problems.value(t.path("channel"), value, "expected the channel as the controller names it: a whole "
                                                   "number (0, 1 ...) or a name (\"A\")")
        return None
    if isinstance(value, int) and not 0 <= value <= MAX_CHANNEL_NUMBER:
        t.problems.value(t.path("channel"), value, f"out of range 0 .. {MAX_CHANNEL_NUMBER}")
        return None
    return value


def _missing(t: Table, key: str):
    t.problems.add(t.where, f"missing {key!r}")
    return None


def _template(t: Table, key: str, channel, *, level: bool, required: bool) -> str | None:
    if not t.has(key):
        return _missing(t, key) if required else ""
    return _template_value(t.problems, t.path(key), t.data[key], channel, level=level)


def _template_value(p: Problems, where: str, value: object, channel, *, level: bool) -> str | None:
    """A command template: ``{channel}`` and, for a set, ``{level}`` (which it must hold)."""
    if not isinstance(value, str) or not value.strip():
        p.value(where, value, "expected a command string, e.g. \"bp {channel} {level}\"")
        return None
    if not value.isascii():
        p.value(where, value, "not ASCII: an LED controller's line protocol is ASCII text")
        return None
    try:
        fields = {f for _text, f, _spec, _conv in string.Formatter().parse(value) if f is not None}
    except ValueError as exc:
        p.value(where, value, f"not a command template ({exc}); a literal brace is written {{{{ or }}}}")
        return None
    allowed = {"channel", "level"} if level else {"channel"}
    unknown = sorted(fields - allowed)
    if unknown:
        p.value(where, value, f"unknown field {{{unknown[0]}}}; a template takes "
                              + " and ".join("{" + a + "}" for a in sorted(allowed)))
        return None
    if level and "level" not in fields:
        p.value(where, value, "has no {level}: the set command must carry the level")
        return None
    try:
        value.format(channel=channel if channel is not None else 0, level=1)
    except (ValueError, TypeError, IndexError, KeyError) as exc:
        p.value(where, value, f"cannot be filled in ({exc}): check the format spec after the colon")
        return None
    return value


def _pattern(t: Table, key: str, default: str, channel, *, group: str = "") -> str | None:
    """A reply's regular expression; ``{channel}`` stands for the channel literally."""
    value = t.text(key, default)
    if not value:
        return value
    try:
        compiled = compile_pattern(value, channel if channel is not None else 0)
    except re.error as exc:
        t.problems.value(t.path(key), value, f"not a regular expression: {exc}")
        return None
    if group and group not in compiled.groupindex:
        t.problems.value(t.path(key), value, f"has no group (?P<{group}>...): the part of the reply that is "
                                             f"the {group}")
        return None
    return value


def compile_pattern(pattern: str, channel) -> re.Pattern:
    return re.compile(pattern.replace("{channel}", re.escape(str(channel))))


def _nidaqmx(t: Table, name: str) -> NidaqLightSpec | None:
    volts = {"between": VOLTS_RANGE, "unit": "V"}
    values = {"device": t.text("device", nonempty='the device as NI MAX names it ("Dev1"), or "sim"'),
              "channel": t.text("channel", nonempty='an analog output ("ao0")'),
              "min_volts": t.number("min_volts", 0.0, **volts), "max_volts": t.number("max_volts", 5.0, **volts)}
    lo, hi = values["min_volts"], values["max_volts"]
    if lo is not None and hi is not None and not lo < hi:
        t.problems.add(t.where, f"min_volts ({fmt(lo)} V, the light off) must be below max_volts ({fmt(hi)} V, "
                                "full light)")
        return None
    if any(v is None for v in values.values()) or not t.ok:
        return None
    return NidaqLightSpec(name=name, **values)


def check_light_ports(lights: dict, controllers: list[dict] | None, optics: dict | None,
                      problems: Problems) -> None:
    """A serial light's port is no controller's nor the optics'; lights sharing a port (channels of
    one LED controller) agree on how the line is spoken."""
    taken = {}
    for c in controllers or []:
        if c["url"] not in (None, SIMULATED):
            taken[port_of(c["url"])] = f"{c['where']} ({c['name']})"
    if optics is not None and optics.get("enabled") and optics.get("url") not in (None, SIMULATED):
        taken[port_of(optics["url"])] = "optics"
    shared: dict[str, tuple[str, SerialLightSpec]] = {}
    for key, spec in lights.items():
        if not isinstance(spec, SerialLightSpec):
            continue
        where = key_path("lights", key)
        port = port_of(spec.url)
        if spec.url != SIMULATED and port in taken:
            problems.value(key_path(where, "url"), spec.url, f"{taken[port]} is on that port already (one port, "
                                                             "one device)")
            continue
        if port in shared:
            other_key, other = shared[port]
            for field in ("baudrate", "line_ending", "timeout_s"):
                if getattr(other, field) != getattr(spec, field):
                    problems.add(where, f"{field} {show(getattr(spec, field))} differs from lights.{other_key}'s "
                                        f"{show(getattr(other, field))} on the same port: one controller, one line")
            if other.channel == spec.channel:
                problems.value(key_path(where, "channel"), spec.channel,
                               f"lights.{other_key} is on that channel of the controller already")
        shared.setdefault(port, (key, spec))
    nidaq = {}
    for key, spec in lights.items():
        if isinstance(spec, NidaqLightSpec):
            if spec.physical_channel in nidaq:
                problems.value(key_path(key_path("lights", key), "channel"), spec.channel,
                               f"lights.{nidaq[spec.physical_channel]} is on {spec.physical_channel} already")
            nidaq.setdefault(spec.physical_channel, key)
