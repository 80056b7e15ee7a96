"""The checks of a rig profile's entries against each other -- one owner per
port and per channel, axes on controllers that exist, keep-out zones and
glass heights of manipulators the profile has, one camera per serial -- and,
at connection, against what the controllers report: each axis's channel
exists and its sensor is of the axis's kind (``GST``)."""

from __future__ import annotations

import re
from collections.abc import Mapping

from fibrobot_core.errors import ProfileError
from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.profile_schema import Problems, did_you_mean, key_path
from fibrobot_core.hardware.profile_specs import RigProfile, manipulator_names

SIMULATED = "sim"


def port_of(url: str) -> str:
    """The port a URL opens, as the OS names it: ``COM3`` and ``com3`` are one port on
    Windows, ``socket://LabHost:5000`` and ``socket://labhost:5000`` one address."""
    url = url.strip()
    if re.fullmatch(r"(?i)(\\\\\.\\)?com\d+", url):
        return url.upper().removeprefix("\\\\.\\")
    m = re.fullmatch(r"(?i)(socket|rfc2217)://([^/:]+)(.*)", url)
    if m:
        return f"{m.group(1).lower()}://{m.group(2).lower()}{m.group(3)}"
    return url


def check_controllers(controllers: list[dict] | None, optics: dict | None, problems: Problems) -> set[str] | None:
    """Unique names and one controller per port (the optics' port included); returns the
    controllers' names (None when they cannot be known: axes are then not checked against them)."""
    if controllers is None:
        return None
    names: dict[str, str] = {}
    ports: dict[object, str] = {}
    for c in controllers:
        name = c["name"]
        if name is not None:
            if name in names:
                problems.value(key_path(c["where"], "name"), name, f"{names[name]} has that name already")
            names.setdefault(name, c["where"])
        owner = f"{c['where']} ({name})" if name else c["where"]
        if c["url"] == SIMULATED:
            if c["sim_unit"] is not None:
                port = (SIMULATED, c["sim_unit"])
                if port in ports:
                    problems.value(key_path(c["where"], "sim_unit"), c["sim_unit"],
                                   f"{ports[port]} is simulated unit {c['sim_unit']} already (one port, one "
                                   "controller)")
                ports.setdefault(port, owner)
        elif c["url"] is not None:
            port = port_of(c["url"])
            if port in ports:
                problems.value(key_path(c["where"], "url"), c["url"],
                               f"{ports[port]} is on that port already (one port, one controller)")
            ports.setdefault(port, owner)
    if optics is not None and optics["url"] not in (None, SIMULATED) and optics["enabled"]:
        port = port_of(optics["url"])
        if port in ports:
            problems.value("optics.url", optics["url"], f"{ports[port]} is on that port already (one port, one "
                                                         "device)")
    return set(names)


def check_axes(axes: list[dict] | None, controllers: set[str] | None, problems: Problems) -> None:
    """Every axis on a controller that exists, on a channel no other axis has."""
    owners: dict[tuple[str, int], str] = {}
    for a in axes or []:
        ctl, channel = a["controller"], a["channel"]
        if ctl is None:
            continue
        if controllers is not None and ctl not in controllers:
            problems.value(key_path(a["where"], "controller"), ctl,
                           f"no such controller{did_you_mean(ctl, controllers)}; the profile's: "
                           f"{', '.join(sorted(controllers)) or 'none'}")
            continue
        if channel is None:
            continue
        if (ctl, channel) in owners:
            problems.value(key_path(a["where"], "channel"), channel,
                           f"channel {channel} of {ctl} is {owners[ctl, channel]}'s already (one axis per channel)")
        owners.setdefault((ctl, channel), a["where"])


def check_manipulator_names(axes: list[dict] | None, keep_out: list[dict], glass: dict | None,
                            problems: Problems) -> None:
    """Keep-out zones and glass heights name manipulators of the profile, spelt as the profile spells them."""
    if axes is None:
        return  # the axes table is malformed: which manipulators there are is not known
    known = manipulator_names(a["name"] for a in axes)
    listing = ", ".join(known) if known else "none (a manipulator is three axes M.x, M.y, M.z)"
    for zone in keep_out:
        name = zone["manipulator"]
        if name is not None and name not in known:
            problems.value(key_path(zone["where"], "manipulator"), name,
                           f"no manipulator {name!r} in this profile{did_you_mean(name, known)}; its "
                           f"manipulators: {listing}")
            zone["manipulator"] = None
    for name in glass or {}:
        if name not in known:
            problems.add("sample.glass_z_um", f"{name!r} is not a manipulator of this profile"
                                              f"{did_you_mean(name, known)}; its manipulators: {listing}")


def check_cameras(cameras: list[dict] | None, problems: Problems) -> None:
    """One camera per name, and per serial number (two profiles' cameras cannot be one)."""
    names: dict[str, str] = {}
    serials: dict[str, str] = {}
    for c in cameras or []:
        if c["name"] is not None:
            if c["name"] in names:
                problems.value(key_path(c["where"], "name"), c["name"], f"{names[c['name']]} has that name already")
            names.setdefault(c["name"], c["where"])
        if c["source"] == "genicam" and c["serial"]:
            if c["serial"] in serials:
                problems.value(key_path(c["where"], "serial"), c["serial"],
                               f"{serials[c['serial']]} has that serial already (one camera, one entry)")
            serials.setdefault(c["serial"], c["where"])


def check_voltage_grippers(axes: list[dict] | None, gripper: dict | None, problems: Problems) -> None:
    """Grippers driven by voltage (axes of kind "end-effector") need the ``[gripper.voltage]``
    calibration, their limits inside it; a calibration no axis uses is a mistake too."""
    if axes is None or gripper is None or gripper.get("voltage_opening_um") is None:
        return
    voltage = [a for a in axes if a["kind"] == "end-effector"]
    table = gripper["voltage_opening_um"]
    if voltage and not table:
        problems.add("gripper", f"{', '.join(a['name'] for a in voltage)}: kind = 'end-effector' (a gripper driven "
                                "by voltage) needs [gripper.voltage] with opening_um and the value measured for each")
        return
    if table and not voltage:
        problems.add("gripper.voltage", "no gripper axis has kind = 'end-effector': the table calibrates grippers "
                                        "driven by voltage; remove it, or give the gripper axes that kind")
        return
    for a in voltage:
        if a["limits"] is not None and not (table[0] <= a["limits"][0] and a["limits"][1] <= table[-1]):
            problems.value(key_path(a["where"], "limits"), list(a["limits"]),
                           f"outside the calibrated openings {table[0]:g} .. {table[-1]:g} µm ([gripper.voltage])",
                           "µm")


def check_connected(profile: RigProfile, controllers: Mapping[str, object]) -> None:
    """Each axis against what its controller reported when it connected
    (``n_channels``, ``sensor_types``: channel -> GST code, None without a
    sensor); :class:`ProfileError` naming every axis that does not match.
    Only the axes of the controllers in ``controllers`` are checked (one that reconnected)."""
    problems = Problems(profile.source)
    for spec in (*profile.axes, *profile.end_effectors):
        if spec.controller not in controllers:
            continue
        ctl = controllers[spec.controller]
        where = key_path("axes", spec.name)
        if not 0 <= spec.channel < ctl.n_channels:
            problems.value(key_path(where, "channel"), spec.channel,
                           f"controller {spec.controller} has {ctl.n_channels} channels (0 .. {ctl.n_channels - 1})")
            continue
        code = ctl.sensor_types.get(spec.channel)
        kind = proto.sensor_kind(code)
        effector = spec.channel in getattr(ctl, "end_effectors", ())
        if spec.kind == "end-effector" or effector:
            if spec.kind != "end-effector":
                problems.add(where, f"controller {spec.controller} channel {spec.channel} is an end effector (a "
                                    "gripper driven by voltage, no sensor): give the axis kind = 'end-effector' "
                                    "and [gripper.voltage], or fix its channel")
            elif not effector:
                problems.add(where, f"kind = 'end-effector', but controller {spec.controller} channel "
                                    f"{spec.channel} reports a positioner (sensor type {proto.sensor_name(code)}): a "
                                    "gripper with a position sensor is kind = 'linear'; or fix its channel")
            continue
        if code in (None, proto.NO_SENSOR_TYPE):
            problems.add(where, f"controller {spec.controller} channel {spec.channel} has no position sensor "
                                "(closed-loop moves need one): check the positioner's cable, or the axis's channel")
        elif kind is None:
            problems.add(where, f"controller {spec.controller} channel {spec.channel} reports sensor type "
                                f"{proto.sensor_name(code)}, neither a linear nor a rotary positioner as Fibrobot "
                                "drives them")
        elif kind != spec.kind:
            problems.add(where, f"kind = {spec.kind!r}, but controller {spec.controller} channel {spec.channel} "
                                f"reports sensor type {proto.sensor_name(code)}: fix the axis's channel or kind in "
                                "the profile, or the cabling")
    if problems.lines:
        raise ProfileError(problems.lines)
