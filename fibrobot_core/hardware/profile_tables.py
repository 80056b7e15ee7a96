"""The tables of a rig profile, each read strictly (:mod:`.profile_schema`):
its known keys, their types, units, ranges and defaults.  A reader returns
the table's entries as plain dicts with a ``where`` (the entry's path) and
None for every value found wrong; :mod:`.profile_checks` checks the entries
against each other and :func:`~.profile.profile_from_mapping` builds the
specs when nothing was wrong."""

from __future__ import annotations

from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.navitar import HOMING_MODES
from fibrobot_core.hardware.profile_schema import (
    BAUD_RATES,
    DEFAULT_SPEED,
    GRIPPER_RANGE_UM,
    HOLD_MS,
    LINEAR_RANGE_UM,
    MARKER_GRID,
    MARKER_SIZE_UM,
    MAX_CHANNEL,
    MISSING,
    NAVITAR_STEPS,
    ROTARY_RANGE_DEG,
    SIM_UNITS,
    SPEED_HINT,
    SPEED_RANGE,
    TIMEOUT_RANGE_S,
    TIP_OFFSET_RANGE_UM,
    UNIT,
    ZOOM_FACTORS,
    Problems,
    Table,
    check_list,
    check_number,
    fmt,
    key_path,
)
from fibrobot_core.hardware.profile_specs import (
    AXIS_KINDS,
    LAYOUTS,
    MANIPULATORS,
    PIXEL_FORMATS,
    REFERENCE_DIRECTIONS,
    CameraSpec,
    GripperSpec,
    OpticsSpec,
    SimulatedCameraSpec,
)

TOP_KEYS = ("name", "layout", "controllers", "axes", "keep_out", "cameras", "optics", "gripper", "marker", "sample",
            "referencing", "lights", "force_sensors", "force_reference")
CONTROLLER_KEYS = ("name", "url", "baudrate", "timeout_s", "sim_unit", "keep_alive_ms")
AXIS_KEYS = ("controller", "channel", "kind", "direction", "limits", "speed", "reference")
REFERENCING_KEYS = ("order", "raise_z_um")
#: the manipulators' Z axes are raised this much after their marks are found (µm; 0: not raised)
REFERENCE_RAISE_Z_UM = 1000.0
REFERENCE_RAISE_RANGE_UM = (0.0, 20000.0)
KEEP_ALIVE_RANGE_MS = (0, 60_000)
KEEP_OUT_KEYS = ("manipulator", "low", "high")
CAMERA_KEYS = ("name", "source", "serial", "path", "cti", "pixel_format", "simulated")
CAMERA_SOURCES = ("sim", "genicam", "replay")
OPTICS_KEYS = ("url", "enabled", "zoom_motor", "zoom_steps", "zoom_factors", "home", "home_timeout_s")
HOME_TIMEOUT_S = (1.0, 600.0)
GRIPPER_KEYS = ("model", "jaw_thickness_um", "tip_width_um", "grasp_length_um", "max_opening_um", "marker_to_tip_um",
                "max_hold_ms", "voltage")
VOLTAGE_KEYS = ("opening_um", "value")
MARKER_KEYS = ("rows", "cols", "pitch_um", "dot_diameter_um", "missing_corner", "jaw_heading_deg")
#: where each manipulator's jaw points in the images (degrees from +u towards +v): N reaches in from the north
#: (the image's top) and points south (+v), S points north, W (from the west, the left) points east (SPEC 1)
DEFAULT_JAW_HEADING_DEG = {"N": 90.0, "S": -90.0, "W": 0.0}
SAMPLE_KEYS = ("glass_z_um",)

#: every axis the rig drives, by name: what it is and so its kind
AXIS_ROLES: dict[str, tuple[str, str]] = {
    **{f"{m}.{a}": (f"manipulator {m}'s {a} axis", "linear") for m in MANIPULATORS for a in "xyz"},
    **{f"gripper.{m}": (f"gripper {m}", "linear") for m in MANIPULATORS},
    "stage.x": ("the XY stage's x axis", "linear"), "stage.y": ("the XY stage's y axis", "linear"),
    "rotary": ("the rotary stage", "rotary"),
}
LIMIT_RANGE = {"linear": LINEAR_RANGE_UM, "rotary": ROTARY_RANGE_DEG, "end-effector": GRIPPER_RANGE_UM}


def read_controllers(value: object, problems: Problems) -> list[dict] | None:
    """The ``[[controllers]]`` entries; None when the list itself is malformed."""
    if value is None:
        problems.add("", "no [[controllers]]: a profile names at least one controller (name, url)")
        return None
    entries = check_list(problems, "controllers", value, "[[controllers]] tables")
    if entries is None:
        return None
    if not entries:
        problems.add("", "no [[controllers]]: a profile names at least one controller (name, url)")
    out = []
    for i, raw in enumerate(entries):
        t = Table(raw, key_path("controllers", i), problems, CONTROLLER_KEYS)
        url = t.text("url", nonempty='a serial port (/dev/ttyUSB0, COM3), socket://host:5000 or "sim"')
        entry = {"where": t.where, "name": t.text("name", nonempty=True), "url": url,
                 "baudrate": t.number("baudrate", 115200, between=(min(BAUD_RATES), max(BAUD_RATES)), whole=True,
                                      unit="baud", choices=BAUD_RATES),
                 "timeout_s": t.number("timeout_s", 1.0, between=TIMEOUT_RANGE_S, unit="s"),
                 "sim_unit": t.number("sim_unit", None, between=(min(SIM_UNITS), max(SIM_UNITS)), whole=True,
                                      choices=SIM_UNITS),
                 "keep_alive_ms": t.number("keep_alive_ms", 2000, between=KEEP_ALIVE_RANGE_MS, whole=True, unit="ms")}
        if url == "sim" and t.ok and not t.has("sim_unit"):
            problems.add(t.where, "url 'sim' needs sim_unit (0, 1 or 2: the simulator's unit of manipulators, of "
                                  "grippers and stages, or of Fibrobot I's voltage grippers and stages)")
            entry["sim_unit"] = None
        out.append(entry)
    return out


def read_axes(value: object, problems: Problems) -> list[dict] | None:
    if value is None:
        return []
    t = Table(value, "axes", problems, tuple(AXIS_ROLES), what="axis")
    if not t.ok:
        return None
    out = []
    for name, raw in t.data.items():
        a = Table(raw, key_path("axes", name), problems, AXIS_KEYS)
        kind = a.text("kind", "linear", allowed=AXIS_KINDS)
        role = AXIS_ROLES.get(name)
        voltage_gripper = kind == "end-effector" and name.startswith("gripper.")
        if kind is not None and role is not None and kind != role[1] and not voltage_gripper:
            problems.value(a.path("kind"), kind, f"{name} is {role[0]}, a {role[1]} axis")
            kind = None
        entry = {"where": a.where, "name": name, "known": role is not None and a.ok,
                 "controller": a.text("controller", nonempty=True),
                 "channel": a.number("channel", between=(0, MAX_CHANNEL), whole=True),
                 "kind": kind, "direction": a.number("direction", 1, between=(-1, 1), whole=True, choices=(1, -1)),
                 "limits": None, "speed": None,
                 "reference": a.text("reference", "", allowed=("", *REFERENCE_DIRECTIONS))}
        if kind is not None:
            entry["limits"] = _limits(a, kind)
            entry["speed"] = a.number("speed", DEFAULT_SPEED[kind], between=SPEED_RANGE[kind], unit=UNIT[kind] + "/s",
                                      hint=SPEED_HINT)
        elif a.ok and not a.has("limits"):
            a.absent("limits", MISSING)  # the limits are needed whatever the kind
        out.append(entry)
    return out


def _limits(a: Table, kind: str) -> tuple[float, float] | None:
    pair = a.vector("limits", 2, between=LIMIT_RANGE[kind], unit=UNIT[kind])
    if pair is None:
        return None
    low, high = pair
    if not low < high:
        a.problems.value(a.path("limits"), list(pair), f"low must be below high ({UNIT[kind]})")
        return None
    return pair


def read_keep_out(value: object, problems: Problems) -> list[dict]:
    entries = [] if value is None else check_list(problems, "keep_out", value, "[[keep_out]] tables") or []
    out = []
    for i, raw in enumerate(entries):
        t = Table(raw, key_path("keep_out", i), problems, KEEP_OUT_KEYS)
        entry = {"where": t.where, "manipulator": t.text("manipulator", nonempty=True),
                 "low": t.vector("low", 3, between=LINEAR_RANGE_UM, unit="µm"),
                 "high": t.vector("high", 3, between=LINEAR_RANGE_UM, unit="µm")}
        if entry["low"] is not None and entry["high"] is not None:
            for axis, lo, hi in zip("xyz", entry["low"], entry["high"]):
                if not lo < hi:
                    problems.add(t.where, f"low {fmt(lo)} is not below high {fmt(hi)} on {axis} (µm): a zone must have "
                                          "low < high on each of x, y, z, or it keeps nothing out")
                    entry["low"] = None
        out.append(entry)
    return out


def read_cameras(value: object, layout: str | None, problems: Problems) -> list[dict] | None:
    if value is None:
        names = ["camera 1"] if layout == "top" else ["camera 1", "camera 2"]
        value = [{"name": n} for n in names]
    entries = check_list(problems, "cameras", value, "[[cameras]] tables")
    if entries is None:
        return None
    out = []
    for i, raw in enumerate(entries):
        t = Table(raw, key_path("cameras", i), problems, CAMERA_KEYS)
        entry = {"where": t.where, "name": t.text("name", nonempty=True),
                 "source": t.text("source", "sim", allowed=CAMERA_SOURCES),
                 "serial": t.text("serial", ""), "path": t.text("path", ""), "cti": t.text("cti", ""),
                 "pixel_format": t.text("pixel_format", CameraSpec.pixel_format, allowed=tuple(PIXEL_FORMATS))}
        entry["simulated"] = read_simulated_camera(t, problems, entry["pixel_format"] or CameraSpec.pixel_format)
        if entry["source"] == "genicam" and t.ok and not entry["serial"]:
            problems.add(t.where, 'a genicam camera needs its serial number (serial = "...")')
        if entry["source"] == "replay" and t.ok and not entry["path"]:
            problems.add(t.where, "a replay camera needs path = an image folder or video file")
        out.append(entry)
    if layout in LAYOUTS:
        wanted = 1 if layout == "top" else 2
        if len(out) != wanted:
            problems.add("", f"layout {layout!r} needs {wanted} camera(s), the profile has {len(out)} "
                             "([[cameras]] tables)")
    return out


#: ``[cameras.simulated]``: key -> (range, unit, whole number); the ranges are what a camera could show
SIMULATED_CAMERA_RANGES = {
    "background_grey": ((0.0, 100.0), "grey"), "leak_rise": ((0.0, 5.0), ""),
    "backlight_gradient": ((0.0, 1.5), ""), "vignetting_corner": ((0.2, 1.0), ""),
    "read_noise_grey": ((0.0, 20.0), "grey"), "full_well_e": ((100.0, 1_000_000.0), "e-"),
    "black_level_grey": ((0.0, 50.0), "grey"), "hot_pixel_fraction": ((0.0, 0.01), ""),
    "dead_pixel_fraction": ((0.0, 0.01), ""), "dust_shadows": ((0, 100), ""),
    "polarizer_floor": ((0.0, 1.0), ""), "polarizer_deg": ((-180.0, 180.0), "deg"),
    "radial_distortion_px": ((-50.0, 50.0), "px"),
}


def read_simulated_camera(camera: Table, problems: Problems, pixel_format: str) -> SimulatedCameraSpec | None:
    """A camera's ``[cameras.simulated]`` table (what a simulated camera renders; a real one's is
    checked, and unused), rendering the camera's ``pixel_format``; absent: the defaults."""
    if not camera.has("simulated"):
        return SimulatedCameraSpec(pixel_format=pixel_format)
    where = camera.path("simulated")
    data = camera.data["simulated"]
    if isinstance(data, dict) and "pixel_format" in data:  # one key for a camera's format, real or simulated
        problems.add(where, f"pixel_format belongs to the camera itself now: move it to its [[cameras]] entry "
                            f"(pixel_format = {data['pixel_format']!r} under name = ...)")
        data = {k: v for k, v in data.items() if k != "pixel_format"}
    # checked whatever the source (a copy of a simulated profile made real keeps it), used only by "sim"
    t = Table(data, where, problems, ("ideal", *SIMULATED_CAMERA_RANGES))
    if not t.ok:
        return None
    default = SimulatedCameraSpec()
    values = {"ideal": t.flag("ideal", default.ideal), "pixel_format": pixel_format}
    for key, (between, unit) in SIMULATED_CAMERA_RANGES.items():
        values[key] = t.number(key, getattr(default, key), between=between, unit=unit,
                               whole=isinstance(between[0], int))
    return None if any(v is None for v in values.values()) else SimulatedCameraSpec(**values)


def read_optics(value: object, problems: Problems) -> dict | None:
    """The optics' fields (``enabled`` among them), or None when the table is malformed."""
    if value is None:
        return {"where": "optics", "enabled": True, "url": "sim", "zoom_motor": 1,
                "zoom_steps": OpticsSpec.zoom_steps, "zoom_factors": OpticsSpec.zoom_factors,
                "home": OpticsSpec.home, "home_timeout_s": OpticsSpec.home_timeout_s}
    t = Table(value, "optics", problems, OPTICS_KEYS)
    if not t.ok:
        return None
    entry = {"where": "optics", "enabled": t.flag("enabled", True), "url": t.text("url", "sim", nonempty=True),
             "zoom_motor": t.number("zoom_motor", 1, between=(1, 2), whole=True, choices=(1, 2)),
             "zoom_steps": _increasing(t, "zoom_steps", OpticsSpec.zoom_steps, between=NAVITAR_STEPS, whole=True,
                                       unit="steps"),
             "zoom_factors": _increasing(t, "zoom_factors", OpticsSpec.zoom_factors, between=ZOOM_FACTORS,
                                         above=True, unit="X"),
             "home": t.text("home", OpticsSpec.home, allowed=HOMING_MODES),
             "home_timeout_s": t.number("home_timeout_s", OpticsSpec.home_timeout_s, between=HOME_TIMEOUT_S,
                                        unit="s")}
    steps, factors = entry["zoom_steps"], entry["zoom_factors"]
    if steps is not None and factors is not None and len(steps) != len(factors):
        problems.add("optics", f"zoom_steps has {len(steps)} values, zoom_factors {len(factors)}: the table needs "
                               "one zoom factor for each step count")
    return entry


def _increasing(t: Table, key: str, default: tuple, **check) -> tuple | None:
    if not t.has(key):
        return t.absent(key, default)
    values = check_list(t.problems, t.path(key), t.data[key], "numbers")
    if values is None:
        return None
    out = [check_number(t.problems, key_path(t.path(key), i), v, **check) for i, v in enumerate(values)]
    if any(v is None for v in out):
        return None
    if len(out) < 2:
        t.problems.value(t.path(key), values, "needs at least 2 values")
        return None
    if any(b <= a for a, b in zip(out, out[1:])):
        t.problems.value(t.path(key), values, "must increase from each value to the next")
        return None
    return tuple(out)


def read_gripper(value: object, problems: Problems) -> dict | None:
    t = Table({} if value is None else value, "gripper", problems, GRIPPER_KEYS)
    if not t.ok:
        return None
    size = {"between": GRIPPER_RANGE_UM, "above": True, "unit": "µm"}
    model = t.text("model", GripperSpec.model, nonempty=True)
    thickness = t.number("jaw_thickness_um", GripperSpec.jaw_thickness_um, **size)
    tip = t.number("tip_width_um", GripperSpec.tip_width_um, **size)
    # the grasping section lies within the tip (absent: SPEC 8's 200 µm, or the whole of a narrower tip)
    grasp = t.number("grasp_length_um", min(GripperSpec.grasp_length_um, tip or GripperSpec.grasp_length_um), **size)
    if grasp is not None and tip is not None and grasp > tip:
        problems.value(t.path("grasp_length_um"), grasp, f"longer than the tip ({fmt(tip)} µm, tip_width_um): the "
                       "grasping section lies within the tip", "µm")
        grasp = None
    return {"model": model, "jaw_thickness_um": thickness, "tip_width_um": tip,
            "grasp_length_um": grasp,
            "max_opening_um": t.number("max_opening_um", GripperSpec.max_opening_um, **size),
            "marker_to_tip_um": t.vector("marker_to_tip_um", 3, None, between=TIP_OFFSET_RANGE_UM, unit="µm"),
            "max_hold_ms": t.number("max_hold_ms", GripperSpec.max_hold_ms, between=HOLD_MS, whole=True, unit="ms"),
            **read_voltage_table(t, problems)}


def read_voltage_table(gripper: Table, problems: Problems) -> dict:
    """``[gripper.voltage]``: a voltage gripper's calibration, the MGOA opening values (1/100 V) measured
    for openings in µm; the openings increasing, the values monotonic and within what MGOA takes."""
    empty = {"voltage_opening_um": (), "voltage_value": ()}
    if not gripper.has("voltage"):
        return empty
    t = Table(gripper.data["voltage"], gripper.path("voltage"), problems, VOLTAGE_KEYS)
    if not t.ok:
        return {"voltage_opening_um": None, "voltage_value": None}
    openings = _increasing(t, "opening_um", MISSING, between=(0.0, GRIPPER_RANGE_UM[1]), unit="µm")
    values = _number_list(t, "value", between=proto.GRIPPER_VALUE_RANGE, whole=True, unit="1/100 V")
    if openings is None or values is None:
        return {"voltage_opening_um": None, "voltage_value": None}
    if len(values) != len(openings):
        problems.add(t.where, f"{len(openings)} openings but {len(values)} values: one value per opening")
        return {"voltage_opening_um": None, "voltage_value": None}
    if any(b == a for a, b in zip(values, values[1:])) or not (
            all(b > a for a, b in zip(values, values[1:])) or all(b < a for a, b in zip(values, values[1:]))):
        problems.value(t.path("value"), list(values), "must be monotonic (all increasing or all decreasing): one "
                                                      "value cannot mean two openings")
        return {"voltage_opening_um": None, "voltage_value": None}
    return {"voltage_opening_um": openings, "voltage_value": values}


def _number_list(t: Table, key: str, **check):
    if not t.has(key):
        t.absent(key, MISSING)
        return None
    raw = t.data[key]
    if not isinstance(raw, list) or len(raw) < 2:
        t.problems.value(t.path(key), raw, "expected a list of at least 2 numbers")
        return None
    out = [check_number(t.problems, key_path(t.path(key), i), v, **check) for i, v in enumerate(raw)]
    return None if any(v is None for v in out) else tuple(out)


def read_marker(value: object, problems: Problems) -> dict | None:
    t = Table({} if value is None else value, "marker", problems, MARKER_KEYS)
    if not t.ok:
        return None
    size = {"between": MARKER_SIZE_UM, "above": True, "unit": "µm"}
    entry = {"rows": t.number("rows", 3, between=MARKER_GRID, whole=True),
             "cols": t.number("cols", 4, between=MARKER_GRID, whole=True),
             "pitch_um": t.number("pitch_um", 250.0, **size), "dot_diameter_um": t.number("dot_diameter_um", 75.0,
                                                                                          **size),
             "missing_corner": t.flag("missing_corner", True),
             "jaw_heading_deg": _jaw_headings(t)}
    pitch, dot = entry["pitch_um"], entry["dot_diameter_um"]
    if pitch is not None and dot is not None and dot >= pitch:
        problems.add("marker", f"dot_diameter_um ({fmt(dot)}) must be below pitch_um ({fmt(pitch)}), or the dots touch")
        entry["pitch_um"] = None
    return entry


def _jaw_headings(t: Table) -> dict | None:
    """``[marker] jaw_heading_deg``: manipulator -> the way its jaw points in the images (the defaults for
    those not given)."""
    if not t.has("jaw_heading_deg"):
        return dict(DEFAULT_JAW_HEADING_DEG)
    raw, where = t.data["jaw_heading_deg"], t.path("jaw_heading_deg")
    if not isinstance(raw, dict):
        t.problems.value(where, raw, "expected a table of manipulator = degrees in the image, e.g. "
                                     "{ N = 90, S = -90, W = 0 }")
        return None
    out = dict(DEFAULT_JAW_HEADING_DEG)
    bad = False
    for k, v in raw.items():
        if k not in MANIPULATORS:
            t.problems.add(key_path(where, k), f"unknown manipulator {k!r}: one of {', '.join(MANIPULATORS)}")
            bad = True
            continue
        out[k] = check_number(t.problems, key_path(where, k), v, between=(-360.0, 360.0), unit="deg")
        bad = bad or out[k] is None
    return None if bad else out


def read_glass(value: object, problems: Problems) -> dict | None:
    """``[sample] glass_z_um``: manipulator -> the glass's height in its frame (µm)."""
    t = Table({} if value is None else value, "sample", problems, SAMPLE_KEYS)
    if not t.has("glass_z_um"):
        return {} if t.ok else None
    raw = t.data["glass_z_um"]
    where = t.path("glass_z_um")
    if not isinstance(raw, dict):
        problems.value(where, raw, "expected a table of manipulator = height in µm, e.g. { N = -300, S = -300 }")
        return None
    heights = {k: check_number(problems, key_path(where, k), v, between=LINEAR_RANGE_UM, unit="µm")
               for k, v in raw.items()}
    return None if any(v is None for v in heights.values()) else heights


def read_referencing(value: object, axis_names: list[str], problems: Problems) -> dict | None:
    """``[referencing]``: ``order``, groups of axis names referenced one group after the other (the axes
    of a group together; each name an axis of the profile, none twice), and ``raise_z_um``, how far the
    manipulators' Z axes are raised once their marks are found.  ``{"order", "raise_z_um"}``."""
    t = Table({} if value is None else value, "referencing", problems, REFERENCING_KEYS)
    if not t.ok:
        return None
    raise_z = t.number("raise_z_um", REFERENCE_RAISE_Z_UM, between=REFERENCE_RAISE_RANGE_UM, unit="µm")
    order = _reference_order(t, axis_names, problems)
    if order is None or raise_z is None:
        return None
    return {"order": order, "raise_z_um": raise_z}


def _reference_order(t: Table, axis_names: list[str], problems: Problems) -> tuple[tuple[str, ...], ...] | None:
    if not t.has("order"):
        return ()
    raw, where = t.data["order"], t.path("order")
    hint = 'expected a list of groups of axis names, e.g. [["N.z", "S.z", "W.z"], ["N.x", "N.y"]]'
    if not isinstance(raw, list) or not all(isinstance(g, list) and g and all(isinstance(n, str) for n in g)
                                            for g in raw):
        problems.value(where, raw, hint)
        return None
    seen: set[str] = set()
    for group in raw:
        for name in group:
            if name not in axis_names:
                problems.value(where, name, f"not an axis of this profile ({', '.join(axis_names)})")
                return None
            if name in seen:
                problems.value(where, name, "listed twice: each axis is referenced once")
                return None
            seen.add(name)
    return tuple(tuple(g) for g in raw)
