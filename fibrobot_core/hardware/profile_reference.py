"""The ``[force_reference]`` table of a rig profile: a stiff reference force sensor on the stage carriage.

A rig that has one pushes each gripper's closed jaw against it before a session: the reference's
reading checks the gripper's own force sensor (a reference load), and the slope of force against
the gripper's travel is the stiffness of the gripper's load path in series with the reference's
own (its certificate), from which the gripper's compliance is found (:mod:`fibrobot_core.automation.
rig_compliance`).  The reference's sensors are ``[[force_sensors]]`` entries attached to
``"reference"`` (one) or ``"reference <axis>"`` (a two-axis sensor: the force is the magnitude of
the two readings, whatever the direction of the push in the glass plane).

Keys: ``sensors`` (their names), ``stiffness_N_per_m`` (the reference's own, from its certificate),
``stage_um`` (the XY stage position, µm, that brings the reference under the grippers: taught),
``stage_deg`` (the rotary stage's angle there, default 0), ``approach`` (per gripper: its position in
its own axes, µm, where its closed jaw stands just short of the reference's side, at the height of
its face, so that moving along its own +y pushes it: taught by jogging), ``push_um`` (the most a push
travels past its approach point), ``force_uN`` (a push stops at this force), ``speed_um_s``.

``[force_reference.simulated]`` is where the simulated rig puts the reference (a vertical post on the
stage carriage): ``at_um`` (its axis, in the sample's frame, µm), ``radius_um``, ``top_um`` (its top
above the glass) and ``axes_deg`` (each sensor's axis in the stage's glass plane).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fibrobot_core.hardware.profile_schema import LINEAR_RANGE_UM, Problems, Table, check_vector, key_path

KEYS = ("sensors", "stiffness_N_per_m", "stage_um", "stage_deg", "approach", "push_um", "force_uN", "speed_um_s",
        "simulated")
SIMULATED_KEYS = ("at_um", "radius_um", "top_um", "axes_deg")
REFERENCE = "reference"  # attached_to of a reference's sensor: "reference" or "reference <axis>"


def is_reference(name: str) -> bool:
    return name == REFERENCE or (name.startswith(REFERENCE + " ") and bool(name[len(REFERENCE) + 1:].strip()))


@dataclass(frozen=True)
class SimulatedReferenceSpec:
    at_um: tuple[float, float] = (2000.0, -4300.0)
    radius_um: float = 250.0
    top_um: float = 300.0
    axes_deg: tuple[float, ...] = (0.0, 90.0)


@dataclass(frozen=True)
class ForceReferenceSpec:
    sensors: tuple[str, ...]
    stiffness_N_per_m: float
    approach_um: dict = field(default_factory=dict)  # gripper -> (x, y, z) in its own axes
    stage_um: tuple[float, float] | None = None
    stage_deg: float = 0.0
    push_um: float = 60.0
    force_uN: float = 20_000.0
    speed_um_s: float = 5.0
    simulated: SimulatedReferenceSpec = SimulatedReferenceSpec()


def read_force_reference(value: object, sensors: list | None, manipulators: set[str] | None,
                         problems: Problems) -> ForceReferenceSpec | None:
    """The ``[force_reference]`` table (None when the profile has none, or it has a problem: recorded)."""
    if value is None:
        return None
    t = Table(value, "force_reference", problems, KEYS)
    if not t.ok:
        return None
    names = _sensors(t, sensors, problems)
    k = t.number("stiffness_N_per_m", between=(1.0, 1e12), above=True, unit="N/m")
    stage = t.vector("stage_um", 2, None, between=LINEAR_RANGE_UM, unit="µm")
    angle = t.number("stage_deg", 0.0, between=(-360.0, 360.0), unit="deg")
    push = t.number("push_um", 60.0, between=(0.0, 2000.0), above=True, unit="µm")
    force = t.number("force_uN", 20_000.0, between=(0.0, 1e7), above=True, unit="µN")
    speed = t.number("speed_um_s", 5.0, between=(0.01, 1000.0), unit="µm/s")
    approach = _approach(t, manipulators, problems)
    simulated = _simulated(t, problems)
    values = (names, k, angle, push, force, speed, approach, simulated)
    if any(v is None for v in values) or (t.has("stage_um") and stage is None):
        return None
    if simulated is not None and len(simulated.axes_deg) != len(names):
        problems.value(key_path("force_reference.simulated", "axes_deg"), list(simulated.axes_deg),
                       f"give one axis per sensor ({len(names)})")
        return None
    return ForceReferenceSpec(sensors=tuple(names), stiffness_N_per_m=k, approach_um=approach, stage_um=stage,
                              stage_deg=angle, push_um=push, force_uN=force, speed_um_s=speed, simulated=simulated)


def _sensors(t: Table, sensors: list, problems: Problems) -> list[str] | None:
    where = t.path("sensors")
    raw = t.data.get("sensors")
    if raw is None:
        problems.add("force_reference", "missing 'sensors' (the names of its [[force_sensors]] entries, attached_to "
                                        "\"reference\" or \"reference <axis>\")")
        return None
    if not isinstance(raw, list) or not 1 <= len(raw) <= 2 or not all(isinstance(s, str) for s in raw):
        problems.value(where, raw, "give a list of one or two sensor names (one axis, or two at right angles)")
        return None
    if sensors is None:  # the [[force_sensors]] have problems of their own (one mistake, one line)
        return list(raw)
    known = {spec.name: spec for _w, spec in sensors}
    ok = True
    for name in raw:
        spec = known.get(name)
        if spec is None:
            problems.value(where, name, f"no [[force_sensors]] entry of that name; the profile's: "
                                        f"{', '.join(known) or 'none'}")
            ok = False
        elif not is_reference(spec.attached_to):
            problems.value(where, name, f"it is attached to {spec.attached_to!r}: a reference's sensors are "
                                        "attached to \"reference\" or \"reference <axis>\"")
            ok = False
    return list(raw) if ok else None


def _approach(t: Table, manipulators: set[str] | None, problems: Problems) -> dict | None:
    where = t.path("approach")
    raw = t.data.get("approach", {})
    if not isinstance(raw, dict):
        problems.value(where, raw, "expected a table of gripper = [x, y, z] (µm, its own axes)")
        return None
    out = {}
    for name, v in raw.items():
        if manipulators is not None and name not in manipulators:
            problems.value(key_path(where, name), v, f"no manipulator {name!r} in this profile; its manipulators: "
                                                     f"{', '.join(sorted(manipulators)) or 'none'}")
            return None
        p = check_vector(problems, key_path(where, name), v, 3, between=LINEAR_RANGE_UM, unit="µm")
        if p is None:
            return None
        out[name] = p
    return out


def _simulated(t: Table, problems: Problems) -> SimulatedReferenceSpec | None:
    if not t.has("simulated"):
        return SimulatedReferenceSpec()
    s = Table(t.data["simulated"], t.path("simulated"), problems, SIMULATED_KEYS)
    if not s.ok:
        return None
    d = SimulatedReferenceSpec()
    at = s.vector("at_um", 2, d.at_um, between=LINEAR_RANGE_UM, unit="µm")
    radius = s.number("radius_um", d.radius_um, between=(1.0, 10_000.0), unit="µm")
    top = s.number("top_um", d.top_um, between=(1.0, 10_000.0), unit="µm")
    raw_axes = s.data.get("axes_deg", list(d.axes_deg))
    if not isinstance(raw_axes, list) or not raw_axes:
        problems.value(s.path("axes_deg"), raw_axes, "give a list of angles (deg), one per sensor")
        return None
    axes = check_vector(problems, s.path("axes_deg"), raw_axes, len(raw_axes), between=(-360.0, 360.0), unit="deg")
    if None in (at, radius, top, axes):
        return None
    return SimulatedReferenceSpec(at_um=tuple(at), radius_um=radius, top_um=top, axes_deg=tuple(axes))
