"""Rig profiles: which controllers, which channels, which limits (TOML).

Selecting real hardware is a profile change, not a code change: a controller
``url`` is a serial port (``/dev/ttyUSB0``, ``COM3``), ``socket://host:5000``
for the MCS Ethernet interface, or ``sim`` for the built-in simulator (its
``sim_unit`` of the default rig).  A profile is read strictly: an unknown
key, a value of the wrong type, a number that is not finite or outside its
physical range, limits or keep-out zones out of order, a keep-out zone of no
manipulator, two devices on one port or two axes on one channel are each
one line of the :class:`~fibrobot_core.errors.ProfileError`, all found in
one pass (``fibrobot profile check P.toml`` prints them; docs/hardware.md
lists every key).  Whether each axis's kind matches its channel's sensor is
checked when the rig connects (:func:`.profile_checks.check_connected`).

The built-in profiles ship inside the package
(``fibrobot_core/hardware/rigs/``, found through ``importlib.resources`` after
any install): the simulated Fibrobot II (``fibrobot2_sim.toml``, the default)
and Fibrobot I (``fibrobot1_sim.toml``, the wet mode's).
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from importlib.resources import files
from pathlib import Path

from fibrobot_core.calibration.marker_pattern import MarkerPattern
from fibrobot_core.errors import ParameterError, ProfileError
from fibrobot_core.hardware import profile_checks as checks
from fibrobot_core.hardware import profile_tables as tables
from fibrobot_core.hardware.profile_force import check_force_sensors, read_force_sensors
from fibrobot_core.hardware.profile_lights import check_light_ports, read_lights
from fibrobot_core.hardware.profile_reference import read_force_reference
from fibrobot_core.hardware.profile_schema import Problems, Table
from fibrobot_core.hardware.profile_specs import (  # noqa: F401 (the profile's types, imported from here)
    AXIS_KINDS,
    IDEAL_CAMERA,
    LAYOUTS,
    AxisSpec,
    CameraSpec,
    ControllerSpec,
    GripperSpec,
    KeepOut,
    OpticsSpec,
    RigProfile,
    manipulator_names,
)

BUILTIN_PROFILES = {"wet": "fibrobot1_sim.toml", "dry-fiber": "fibrobot2_sim.toml", "bond": "fibrobot2_sim.toml"}


def builtin_profile(mode: str = "dry-fiber") -> Path:
    """The built-in simulated rig profile of ``mode`` (a file inside the installed package)."""
    try:
        name = BUILTIN_PROFILES[mode]
    except KeyError:
        raise ParameterError(f"mode must be one of {', '.join(BUILTIN_PROFILES)}; got {mode!r}") from None
    return Path(str(files("fibrobot_core.hardware") / "rigs" / name))


DEFAULT_PROFILE = builtin_profile("dry-fiber")


def profile_from_mapping(data: dict, source: str = "rig profile") -> RigProfile:
    """The profile of a parsed TOML document; :class:`ProfileError` listing every problem, one line each."""
    problems = Problems(source)
    top = Table(data, "", problems, tables.TOP_KEYS)
    d = top.data
    name = top.text("name", "unnamed rig")
    layout = top.text("layout", "stereo", allowed=LAYOUTS)
    controllers = tables.read_controllers(d.get("controllers"), problems) if top.ok else None
    axes = tables.read_axes(d.get("axes"), problems)
    keep_out = tables.read_keep_out(d.get("keep_out"), problems)
    cameras = tables.read_cameras(d.get("cameras"), layout, problems)
    optics = tables.read_optics(d.get("optics"), problems)
    gripper = tables.read_gripper(d.get("gripper"), problems)
    marker = tables.read_marker(d.get("marker"), problems)
    glass = tables.read_glass(d.get("sample"), problems)
    referencing = tables.read_referencing(d.get("referencing"), [a["name"] for a in axes or ()], problems)
    lights = read_lights(d.get("lights"), problems)
    force_sensors = read_force_sensors(d.get("force_sensors"), problems)
    names = checks.check_controllers(controllers, optics, problems)
    checks.check_axes(axes, names, problems)
    checks.check_manipulator_names(axes, keep_out, glass, problems)
    checks.check_cameras(cameras, problems)
    check_light_ports(lights, controllers, optics, problems)
    checks.check_voltage_grippers(axes, gripper, problems)
    check_force_sensors(force_sensors, axes, names, problems)
    manipulators = set(manipulator_names(a["name"] for a in axes)) if axes else None
    raw_sensors = d.get("force_sensors")  # (its sensors' names checked only when every entry could be read)
    complete = raw_sensors is None or (isinstance(raw_sensors, list) and len(force_sensors) == len(raw_sensors))
    force_reference = read_force_reference(d.get("force_reference"), force_sensors if complete else None,
                                           manipulators, problems)
    problems.raise_if_any()
    return RigProfile(
        name=name, layout=layout, source=source,
        controllers=tuple(ControllerSpec(**_fields(c)) for c in controllers),
        axes=tuple(AxisSpec(**_fields(a, "known")) for a in axes if a["kind"] != "end-effector"),
        end_effectors=tuple(AxisSpec(**_fields(a, "known")) for a in axes if a["kind"] == "end-effector"),
        keep_out=tuple(KeepOut(**_fields(k)) for k in keep_out),
        cameras=tuple(CameraSpec(**_fields(c)) for c in cameras),
        optics=OpticsSpec(**_fields(optics, "enabled")) if optics["enabled"] else None,
        gripper=GripperSpec(**gripper), marker=MarkerPattern(**_fields(marker, "jaw_heading_deg")),
        jaw_heading_deg=dict(marker["jaw_heading_deg"]), glass_z_um=dict(glass),
        reference_groups=referencing["order"], reference_raise_z_um=float(referencing["raise_z_um"]), lights=lights,
        force_sensors=tuple(spec for _where, spec in force_sensors), force_reference=force_reference,
    )


def _fields(entry: dict, *leave_out: str) -> dict:
    return {k: v for k, v in entry.items() if k != "where" and k not in leave_out}


def _ideal(spec):
    """The ideal camera behind the same lens (its distortion is the optics', not the sensor's)."""
    return replace(IDEAL_CAMERA, radial_distortion_px=spec.radial_distortion_px)


def with_ideal_cameras(profile: RigProfile) -> RigProfile:
    """The profile with its simulated cameras rendering the ideal camera (a uniform dark
    background, constant noise, no defects, Mono8: what tests of other things than imaging ask for), behind
    the same lenses (their radial distortion kept)."""
    return replace(profile, cameras=tuple(
        replace(c, simulated=_ideal(c.simulated), pixel_format=IDEAL_CAMERA.pixel_format) if c.source == "sim" else c
        for c in profile.cameras))


def load_profile(path: str | Path | None = None) -> RigProfile:
    """The rig profile in ``path`` (default: the built-in Fibrobot II's), checked completely."""
    path = Path(path) if path else DEFAULT_PROFILE
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise ProfileError([f"cannot read rig profile {path}: {exc.strerror or exc}"]) from exc
    except UnicodeDecodeError as exc:
        raise ProfileError([f"rig profile {path} is not UTF-8 text (byte {exc.start}): save it as UTF-8"]) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError([f"rig profile {path} is not valid TOML: {exc}"]) from exc
    return profile_from_mapping(data, str(path))
