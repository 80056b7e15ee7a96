"""Rig profiles: which controllers, which channels, which limits (TOML).

Selecting real hardware is a profile change, not a code change: a controller
``url`` is a serial port (``/dev/ttyUSB0``, ``COM3``), ``socket://host:5000``
for the MCS Ethernet interface, or ``sim`` for the built-in simulator (its
``sim_unit`` of the default rig).  Every field is checked with a message that
names it.  The built-in profiles ship inside the package
(``fibrobot_core/hardware/rigs/``, found through ``importlib.resources`` after
any install): the simulated Fibrobot II (``fibrobot2_sim.toml``, the default)
and Fibrobot I (``fibrobot1_sim.toml``, the wet mode's).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

from fibrobot_core.calibration.marker_pattern import MarkerPattern
from fibrobot_core.errors import ParameterError

BUILTIN_PROFILES = {"wet": "fibrobot1_sim.toml", "dry-fiber": "fibrobot2_sim.toml", "bond": "fibrobot2_sim.toml"}


def builtin_profile(mode: str = "dry-fiber") -> Path:
    """The built-in simulated rig profile of ``mode`` (a file inside the installed package)."""
    try:
        name = BUILTIN_PROFILES[mode]
    except KeyError:
        raise ParameterError(f"mode must be one of {', '.join(BUILTIN_PROFILES)}; got {mode!r}") from None
    return Path(str(files("fibrobot_core.hardware") / "rigs" / name))


DEFAULT_PROFILE = builtin_profile("dry-fiber")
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
class CameraSpec:
    """One camera: ``source`` "sim" (the simulated rig's), "genicam" (by
    ``serial``) or "replay" (``path``: an image folder or a video file)."""

    name: str
    source: str = "sim"
    serial: str = ""
    path: str = ""
    cti: str = ""  # GenTL producer (.cti) for genicam; default: $GENICAM_GENTL64_PATH's first .cti


@dataclass(frozen=True)
class OpticsSpec:
    """The Navitar zoom and focus controller (``url``: a serial port or "sim")."""

    url: str = "sim"
    zoom_motor: int = 1
    zoom_steps: tuple[int, ...] = (0, 2000, 5000, 9000, 14000, 20000, 26000)  # assumed nominal table
    zoom_factors: tuple[float, ...] = (0.58, 0.8, 1.2, 2.0, 3.3, 5.0, 7.0)


@dataclass(frozen=True)
class GripperSpec:
    model: str = "SG-1730-M"
    jaw_thickness_um: float = 250.0  # the jaws' extent along the fiber when grasping
    tip_width_um: float = 250.0
    max_opening_um: float = 1000.0
    # from the tracked marker dot to the jaw's tip, in the manipulator's frame: the
    # nominal value for when a calibration has not measured it (Fibrobot I's one camera cannot)
    marker_to_tip_um: tuple[float, float, float] | None = None


LAYOUTS = ("stereo", "top")


@dataclass(frozen=True)
class RigProfile:
    name: str
    controllers: tuple[ControllerSpec, ...]
    axes: tuple[AxisSpec, ...]
    keep_out: tuple[KeepOut, ...] = field(default=())
    layout: str = "stereo"  # "stereo": Fibrobot II's two tilted cameras; "top": Fibrobot I's one top camera
    cameras: tuple[CameraSpec, ...] = (CameraSpec("camera 1"), CameraSpec("camera 2"))
    optics: OpticsSpec | None = OpticsSpec()
    gripper: GripperSpec = GripperSpec()
    # the glass's height in each manipulator's frame (µm, the frame of its marker dot), measured
    # once by touching down; used when the calibration has no rotary axis (which lies on the glass)
    glass_z_um: dict = field(default_factory=dict)
    marker: MarkerPattern = MarkerPattern()
    source: str = "built-in"  # where the profile was read from

    @property
    def simulated(self) -> bool:
        """Every device of the profile is the built-in simulator's."""
        return (all(c.url == "sim" for c in self.controllers) and all(c.source == "sim" for c in self.cameras)
                and (self.optics is None or self.optics.url == "sim"))

    @property
    def partly_simulated(self) -> bool:
        return (any(c.url == "sim" for c in self.controllers) or any(c.source == "sim" for c in self.cameras)
                or (self.optics is not None and self.optics.url == "sim"))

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


def _number(table: dict, key: str, where: str, default: float, *, low: float = 0.0) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= low:
        raise ParameterError(f"{where}.{key} = {value!r}: expected a number above {low:g}")
    return float(value)


def _only(table: Any, known: set[str], where: str) -> dict:
    if not isinstance(table, dict):
        raise ParameterError(f"{where} must be a table")
    unknown = sorted(set(table) - known)
    if unknown:
        raise ParameterError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}")
    return table


def _cameras(data: dict, layout: str, source: str) -> tuple[CameraSpec, ...]:
    default = [{"name": "camera 1"}] if layout == "top" else [{"name": "camera 1"}, {"name": "camera 2"}]
    entries = data.get("cameras", default)
    if not isinstance(entries, list):
        raise ParameterError(f"{source}: cameras must be a list of [[cameras]] tables")
    cams = []
    for i, c in enumerate(entries):
        where = f"{source}: cameras[{i}]"
        c = _only(c, {"name", "source", "serial", "path", "cti"}, where)
        cam = CameraSpec(name=_need(c, "name", where, str), source=str(c.get("source", "sim")),
                         serial=str(c.get("serial", "")), path=str(c.get("path", "")), cti=str(c.get("cti", "")))
        if cam.source not in ("sim", "genicam", "replay"):
            raise ParameterError(f"{where}.source = {cam.source!r}: allowed sim, genicam, replay")
        if cam.source == "genicam" and not cam.serial:
            raise ParameterError(f"{where}: a genicam camera needs its serial number (serial = \"...\")")
        if cam.source == "replay" and not cam.path:
            raise ParameterError(f"{where}: a replay camera needs path = an image folder or video file")
        cams.append(cam)
    wanted = 1 if layout == "top" else 2
    if len(cams) != wanted:
        raise ParameterError(f"{source}: layout {layout!r} needs {wanted} camera(s), the profile has {len(cams)}")
    return tuple(cams)


def _optics(data: dict, source: str) -> OpticsSpec | None:
    if "optics" not in data:
        return OpticsSpec()
    o = _only(data["optics"], {"url", "zoom_motor", "zoom_steps", "zoom_factors", "enabled"}, f"{source}: optics")
    where = f"{source}: optics"
    if o.get("enabled", True) is False:
        return None
    spec = OpticsSpec(url=str(o.get("url", "sim")), zoom_motor=int(o.get("zoom_motor", 1)),
                      zoom_steps=tuple(o.get("zoom_steps", OpticsSpec.zoom_steps)),
                      zoom_factors=tuple(o.get("zoom_factors", OpticsSpec.zoom_factors)))
    if spec.zoom_motor not in (1, 2):
        raise ParameterError(f"{where}.zoom_motor = {spec.zoom_motor}: must be 1 or 2")
    steps, factors = spec.zoom_steps, spec.zoom_factors
    if len(steps) != len(factors) or len(steps) < 2:
        raise ParameterError(f"{where}: zoom_steps and zoom_factors need the same length, at least 2")
    if any(b <= a for a, b in zip(steps, steps[1:])) or any(b <= a for a, b in zip(factors, factors[1:])):
        raise ParameterError(f"{where}: zoom_steps and zoom_factors must both increase")
    return spec


def profile_from_mapping(data: dict, source: str = "rig profile") -> RigProfile:
    known = {"name", "controllers", "axes", "keep_out", "layout", "cameras", "optics", "gripper", "marker", "sample"}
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
    layout = data.get("layout", "stereo")
    if layout not in LAYOUTS:
        raise ParameterError(f"{source}: layout = {layout!r}: allowed {', '.join(LAYOUTS)}")
    g = _only(data.get("gripper", {}), {"model", "jaw_thickness_um", "tip_width_um", "max_opening_um",
                                        "marker_to_tip_um"}, f"{source}: gripper")
    tip = g.get("marker_to_tip_um")
    if tip is not None and not (isinstance(tip, list) and len(tip) == 3
                                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in tip)):
        raise ParameterError(f"{source}: gripper.marker_to_tip_um must be [x, y, z] in µm, got {tip!r}")
    gripper = GripperSpec(model=str(g.get("model", GripperSpec.model)),
                          jaw_thickness_um=_number(g, "jaw_thickness_um", f"{source}: gripper", 250.0),
                          tip_width_um=_number(g, "tip_width_um", f"{source}: gripper", 250.0),
                          max_opening_um=_number(g, "max_opening_um", f"{source}: gripper", 1000.0),
                          marker_to_tip_um=None if tip is None else tuple(float(v) for v in tip))
    sample = _only(data.get("sample", {}), {"glass_z_um"}, f"{source}: sample")
    glass = sample.get("glass_z_um", {})
    if not isinstance(glass, dict) or not all(k in ("N", "S", "W") and isinstance(v, (int, float))
                                              and not isinstance(v, bool) for k, v in glass.items()):
        raise ParameterError(f"{source}: sample.glass_z_um must map manipulators (N, S, W) to heights in µm, "
                             f"got {glass!r}")
    m = _only(data.get("marker", {}), {"rows", "cols", "pitch_um", "dot_diameter_um"}, f"{source}: marker")
    where = f"{source}: marker"
    marker = MarkerPattern(rows=int(_number(m, "rows", where, 3, low=1)), cols=int(_number(m, "cols", where, 4, low=1)),
                        pitch_um=_number(m, "pitch_um", where, 250.0),
                        dot_diameter_um=_number(m, "dot_diameter_um", where, 75.0))
    if marker.dot_diameter_um >= marker.pitch_um:
        raise ParameterError(f"{where}: dot_diameter_um ({marker.dot_diameter_um:g}) must be below pitch_um "
                             f"({marker.pitch_um:g}), or the dots touch")
    return RigProfile(name=name, controllers=tuple(controllers), axes=tuple(axes), keep_out=tuple(keep_out),
                      layout=layout, cameras=_cameras(data, layout, source), optics=_optics(data, source),
                      gripper=gripper, marker=marker, source=source,
                      glass_z_um={k: float(v) for k, v in glass.items()})


def load_profile(path: str | Path | None = None) -> RigProfile:
    path = Path(path) if path else DEFAULT_PROFILE
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except OSError as exc:
        raise ParameterError(f"cannot read rig profile {path}: {exc.strerror or exc}") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"rig profile {path} is not valid TOML: {exc}") from exc
    return profile_from_mapping(data, str(path))
