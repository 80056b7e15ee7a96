"""Rig profiles: which controllers, which channels, which limits (TOML).

Selecting real hardware is a profile change, not a code change: a controller
``url`` is a serial port (``/dev/ttyUSB0``, ``COM3``), ``socket://host:5000``
for the MCS Ethernet interface, or ``sim`` for the built-in simulator (its
``sim_unit`` of the default rig).  Every field is checked with a message that
names it; the default simulated Fibrobot II profile is
``resources/rigs/fibrobot2_sim.toml``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fibrobot_core.errors import ParameterError

DEFAULT_PROFILE = Path(__file__).resolve().parents[2] / "resources" / "rigs" / "fibrobot2_sim.toml"
AXIS_KINDS = ("linear", "rotary")


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    url: str  # serial port, socket://host:port, or "sim"
    baudrate: int = 115200
    timeout_s: float = 1.0
    sim_unit: int | None = None


@dataclass(frozen=True)
class AxisSpec:
    name: str  # e.g. "N.x", "gripper.N", "rotary"
    controller: str
    channel: int
    kind: str = "linear"
    direction: int = 1
    limits: tuple[float, float] = (-10_000.0, 10_000.0)  # µm, or degrees for rotary
    speed: float = 1000.0  # µm/s or deg/s


@dataclass(frozen=True)
class KeepOut:
    """A box no point of a manipulator may be commanded into, in its own frame (µm)."""

    manipulator: str
    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(lo <= v <= hi for lo, v, hi in zip(self.low, p, self.high))


@dataclass(frozen=True)
class RigProfile:
    name: str
    controllers: tuple[ControllerSpec, ...]
    axes: tuple[AxisSpec, ...]
    keep_out: tuple[KeepOut, ...] = field(default=())

    def axis(self, name: str) -> AxisSpec:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)


def _need(table: dict, key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if key not in table:
        raise ParameterError(f"{where}: missing {key!r}")
    value = table[key]
    if isinstance(value, bool) and kind is not bool or not isinstance(value, kind):
        raise ParameterError(f"{where}.{key} = {value!r}: expected {getattr(kind, '__name__', kind)}")
    return value


def _pair(value: Any, where: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise ParameterError(f"{where} = {value!r}: expected [low, high] numbers")
    lo, hi = float(value[0]), float(value[1])
    if lo >= hi:
        raise ParameterError(f"{where} = {value!r}: low must be below high")
    return lo, hi


def profile_from_mapping(data: dict, source: str = "rig profile") -> RigProfile:
    known = {"name", "controllers", "axes", "keep_out"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ParameterError(f"{source}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}")
    name = str(data.get("name", "unnamed rig"))
    controllers = []
    for i, c in enumerate(data.get("controllers", [])):
        where = f"{source}: controllers[{i}]"
        ctl = ControllerSpec(
            name=_need(c, "name", where, str), url=_need(c, "url", where, str),
            baudrate=int(c.get("baudrate", 115200)), timeout_s=float(c.get("timeout_s", 1.0)),
            sim_unit=c.get("sim_unit"),
        )
        if ctl.baudrate not in (9600, 19200, 38400, 57600, 115200):
            raise ParameterError(f"{where}.baudrate = {ctl.baudrate}: the MCS supports 9600 .. 115200")
        if ctl.url == "sim" and not isinstance(ctl.sim_unit, int):
            raise ParameterError(f"{where}: url 'sim' needs sim_unit (0 or 1)")
        controllers.append(ctl)
    names = [c.name for c in controllers]
    if not controllers:
        raise ParameterError(f"{source}: no [[controllers]]")
    if len(set(names)) != len(names):
        raise ParameterError(f"{source}: controller names must be unique: {names}")
    axes = []
    used: set[tuple[str, int]] = set()
    for axis_name, a in data.get("axes", {}).items():
        where = f"{source}: axes.{axis_name}"
        kind = a.get("kind", "linear")
        if kind not in AXIS_KINDS:
            raise ParameterError(f"{where}.kind = {kind!r}: allowed {', '.join(AXIS_KINDS)}")
        spec = AxisSpec(
            name=axis_name, controller=_need(a, "controller", where, str), channel=_need(a, "channel", where, int),
            kind=kind, direction=int(a.get("direction", 1)),
            limits=_pair(_need(a, "limits", where, list), f"{where}.limits"),
            speed=float(a.get("speed", 1000.0 if kind == "linear" else 30.0)),
        )
        if spec.controller not in names:
            raise ParameterError(f"{where}.controller = {spec.controller!r}: no such controller ({', '.join(names)})")
        if spec.direction not in (1, -1):
            raise ParameterError(f"{where}.direction = {spec.direction}: must be 1 or -1")
        if spec.speed <= 0:
            raise ParameterError(f"{where}.speed = {spec.speed:g}: must be positive")
        if (spec.controller, spec.channel) in used:
            raise ParameterError(f"{where}: channel {spec.channel} of {spec.controller} is used twice")
        used.add((spec.controller, spec.channel))
        axes.append(spec)
    keep_out = []
    for i, k in enumerate(data.get("keep_out", [])):
        where = f"{source}: keep_out[{i}]"
        lows, highs = k.get("low"), k.get("high")
        if not (isinstance(lows, list) and isinstance(highs, list) and len(lows) == len(highs) == 3):
            raise ParameterError(f"{where}: low and high must be [x, y, z] in µm")
        keep_out.append(KeepOut(_need(k, "manipulator", where, str), tuple(map(float, lows)), tuple(map(float, highs))))
    return RigProfile(name=name, controllers=tuple(controllers), axes=tuple(axes), keep_out=tuple(keep_out))


def load_profile(path: str | Path | None = None) -> RigProfile:
    path = Path(path) if path else DEFAULT_PROFILE
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except OSError as exc:
        raise ParameterError(f"cannot read rig profile {path}: {exc.strerror or exc}") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"rig profile {path} is not valid TOML: {exc}") from exc
    return profile_from_mapping(data, str(path))
