"""The ``[[force_sensors]]`` tables of a rig profile, read strictly like the rest of it
(:mod:`.profile_schema`), and checked against the profile's grippers and controllers -- and,
at connection, against what the controller reports of the channel.

Each entry has a ``kind``:

- ``"mcs"``: a force sensor on an end-effector channel of a SmarAct MCS (``controller``, the
  name of a ``[[controllers]]`` entry, and ``channel``), read with ``GF``; simulated when that
  controller is (``url = "sim"``);
- ``"daq"``: an analog voltage on an NI DAQ (``device`` as NI MAX names it, ``channel`` the
  analog input, e.g. ``"ai0"``: the physical channel ``Dev1/ai0``), converted with
  ``sensitivity_uN_per_V`` and ``offset_V``; ``device = "sim"`` is the built-in simulated DAQ.

``[force_sensors.simulated]`` (after its entry) gives the simulated sensor's own flaws (noise,
drift, offset); checked for every sensor, used only by a simulated one (as ``[cameras.simulated]``).
"""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.errors import ProfileError
from fibrobot_core.hardware.profile_schema import (
    MAX_CHANNEL,
    Problems,
    Table,
    check_list,
    did_you_mean,
    key_path,
)

SIMULATED = "sim"
KINDS = ("mcs", "daq")
COMMON_KEYS = ("name", "kind", "attached_to", "range_uN", "max_rate_hz", "simulated")
MCS_KEYS = (*COMMON_KEYS, "controller", "channel")
DAQ_KEYS = (*COMMON_KEYS, "device", "channel", "sensitivity_uN_per_V", "offset_V")
SIMULATED_KEYS = ("noise_uN", "drift_uN_per_s", "offset_uN", "stiffness_N_per_m")
RANGE_UN = (0.0, 10_000_000.0)  # up to 10 N (GF's signed 32-bit count of 1/10 µN would reach 214 N)
RATE_HZ = (0.0, 100_000.0)
SENSITIVITY_UN_PER_V = (-1e9, 1e9)
VOLTS = (-10.0, 10.0)  # an NI DAQ's analog inputs (the widest range of the common boards)
PROBE = "probe"  # attached_to: a probe not on a gripper is named "probe" or "probe <name>"
REFERENCE = "reference"  # attached_to: a reference on the stage ("reference", "reference <axis>")


@dataclass(frozen=True)
class SimulatedForceSpec:
    """A simulated sensor's own physics (``[force_sensors.simulated]``): Gaussian noise (σ), a linear
    drift on the simulated clock, the offset it reads unloaded until tared, and its own spring (a
    force sensor deflects under load: in series with what it measures)."""

    noise_uN: float = 0.5
    drift_uN_per_s: float = 0.02
    offset_uN: float = 20.0
    stiffness_N_per_m: float = 2000.0


@dataclass(frozen=True)
class McsForceSpec:
    name: str
    attached_to: str
    controller: str
    channel: int
    range_uN: float
    max_rate_hz: float
    simulated: SimulatedForceSpec = SimulatedForceSpec()
    kind: str = "mcs"


@dataclass(frozen=True)
class DaqForceSpec:
    name: str
    attached_to: str
    device: str
    channel: str
    sensitivity_uN_per_V: float
    range_uN: float
    max_rate_hz: float
    offset_V: float = 0.0
    simulated: SimulatedForceSpec = SimulatedForceSpec()
    kind: str = "daq"

    @property
    def physical_channel(self) -> str:
        return f"{self.device}/{self.channel}"

    @property
    def is_simulated(self) -> bool:
        return self.device == SIMULATED


def read_force_sensors(value: object, problems: Problems) -> list[tuple[str, McsForceSpec | DaqForceSpec]]:
    """The ``[[force_sensors]]`` entries as (where, spec) (an entry with a problem is left out, its problem
    recorded)."""
    if value is None:
        return []
    entries = check_list(problems, "force_sensors", value, "[[force_sensors]] tables")
    out = []
    for i, raw in enumerate(entries or []):
        where = key_path("force_sensors", i)
        kind = raw.get("kind") if isinstance(raw, dict) else None
        if isinstance(raw, dict) and kind not in KINDS:
            got = "missing" if kind is None else f"= {kind!r}"
            problems.add(where, f"kind {got}{did_you_mean(str(kind), KINDS) if kind is not None else ''}: give "
                                "\"mcs\" (a sensor on an MCS end-effector channel: controller, channel) or \"daq\" "
                                "(an analog input of an NI DAQ: device, channel, sensitivity_uN_per_V)")
            continue
        t = Table(raw, where, problems, MCS_KEYS if kind == "mcs" else DAQ_KEYS)
        if not t.ok:
            continue
        common = {"name": t.text("name", nonempty='the sensor\'s name, e.g. "W force"'),
                  "attached_to": t.text("attached_to", nonempty='the gripper it sits on ("W", "S" ...) or "probe"'),
                  "range_uN": t.number("range_uN", between=RANGE_UN, above=True, unit="µN"),
                  "max_rate_hz": t.number("max_rate_hz", between=RATE_HZ, above=True, unit="Hz"),
                  "simulated": _simulated(t, problems)}
        if kind == "mcs":
            own = {"controller": t.text("controller", nonempty="the name of a [[controllers]] entry"),
                   "channel": t.number("channel", between=(0, MAX_CHANNEL), whole=True)}
        else:
            own = {"device": t.text("device", nonempty='the device as NI MAX names it ("Dev1"), or "sim"'),
                   "channel": t.text("channel", nonempty='an analog input ("ai0")'),
                   "sensitivity_uN_per_V": t.number("sensitivity_uN_per_V", between=SENSITIVITY_UN_PER_V,
                                                    unit="µN/V"),
                   "offset_V": t.number("offset_V", 0.0, between=VOLTS, unit="V")}
            if own["sensitivity_uN_per_V"] == 0:
                problems.value(t.path("sensitivity_uN_per_V"), 0, "must not be 0: the µN one volt stands for (the "
                                                                   "sensor's data sheet, or measured with a weight)")
                own["sensitivity_uN_per_V"] = None
        values = {**common, **own}
        if any(v is None for v in values.values()):
            continue
        out.append((where, (McsForceSpec if kind == "mcs" else DaqForceSpec)(**values)))
    return out


def _simulated(t: Table, problems: Problems) -> SimulatedForceSpec | None:
    if not t.has("simulated"):
        return SimulatedForceSpec()
    s = Table(t.data["simulated"], t.path("simulated"), problems, SIMULATED_KEYS)
    if not s.ok:
        return None
    default = SimulatedForceSpec()
    values = {"noise_uN": s.number("noise_uN", default.noise_uN, between=(0.0, 1e6), unit="µN"),
              "drift_uN_per_s": s.number("drift_uN_per_s", default.drift_uN_per_s, between=(-1e4, 1e4), unit="µN/s"),
              "offset_uN": s.number("offset_uN", default.offset_uN, between=(-1e7, 1e7), unit="µN"),
              "stiffness_N_per_m": s.number("stiffness_N_per_m", default.stiffness_N_per_m, between=(1.0, 1e9),
                                            unit="N/m")}
    return None if any(v is None for v in values.values()) else SimulatedForceSpec(**values)


def check_force_sensors(sensors: list[tuple[str, McsForceSpec | DaqForceSpec]], axes: list[dict] | None,
                        controllers: set[str] | None, problems: Problems) -> None:
    """Names unique; each on a gripper of the profile (or a probe), one sensor per gripper; an MCS
    sensor on a controller of the profile, on a channel no axis and no other sensor has; a DAQ
    sensor on an input no other has."""
    grippers = sorted({a["name"].partition(".")[2] for a in axes or () if a["name"].startswith("gripper.")})
    listing = ", ".join(grippers) or "none"
    names: dict[str, str] = {}
    on: dict[str, str] = {}
    channels = {(a["controller"], a["channel"]): f"axis {a['name']}" for a in axes or ()
                if a["controller"] is not None and a["channel"] is not None}
    inputs: dict[str, str] = {}
    for where, spec in sensors:
        if spec.name in names:
            problems.value(key_path(where, "name"), spec.name, f"{names[spec.name]} has that name already")
        names.setdefault(spec.name, where)
        target = spec.attached_to
        if axes is not None and target not in grippers and not _is_probe(target):
            problems.value(key_path(where, "attached_to"), target,
                           f"no gripper {target!r} in this profile{did_you_mean(target, grippers)}; its grippers "
                           f"(axes gripper.<name>): {listing}; or a probe not on a gripper: \"probe\" or "
                           "\"probe <name>\"; or a reference on the stage: \"reference\" or \"reference <axis>\"")
        elif target in on:
            problems.value(key_path(where, "attached_to"), target, f"{on[target]} is on {target} already (one force "
                                                                   "sensor per gripper or probe)")
        on.setdefault(target, spec.name)
        if isinstance(spec, McsForceSpec):
            if controllers is not None and spec.controller not in controllers:
                problems.value(key_path(where, "controller"), spec.controller,
                               f"no such controller{did_you_mean(spec.controller, controllers)}; the profile's: "
                               f"{', '.join(sorted(controllers)) or 'none'}")
                continue
            key = (spec.controller, spec.channel)
            if key in channels:
                problems.value(key_path(where, "channel"), spec.channel,
                               f"channel {spec.channel} of {spec.controller} is {channels[key]}'s already (one device "
                               "per channel)")
            channels.setdefault(key, f"force sensor {spec.name}")
        else:
            if spec.physical_channel in inputs:
                problems.value(key_path(where, "channel"), spec.channel,
                               f"force sensor {inputs[spec.physical_channel]} is on {spec.physical_channel} already")
            inputs.setdefault(spec.physical_channel, spec.name)


def _is_probe(name: str) -> bool:
    """A probe not on a gripper, or a reference on the stage (:mod:`.profile_reference`)."""
    return any(name == word or (name.startswith(word + " ") and bool(name[len(word) + 1:].strip()))
               for word in (PROBE, REFERENCE))


def check_force_connected(profile, controllers) -> None:
    """Each MCS force sensor's channel exists on its controller and is an end effector (``GCT`` 1);
    :class:`ProfileError` naming every one that is not."""
    problems = Problems(profile.source)
    for i, spec in enumerate(profile.force_sensors):
        if not isinstance(spec, McsForceSpec) or spec.controller not in controllers:
            continue
        ctl = controllers[spec.controller]
        where = key_path(key_path("force_sensors", i), "channel")
        if not 0 <= spec.channel < ctl.n_channels:
            problems.value(where, spec.channel, f"controller {spec.controller} has {ctl.n_channels} channels "
                                                f"(0 .. {ctl.n_channels - 1})")
        elif spec.channel not in getattr(ctl, "end_effectors", ()):
            problems.value(where, spec.channel, f"controller {spec.controller} channel {spec.channel} is not an end "
                                                "effector (GCT): a force sensor is read on the end-effector channel "
                                                "it is plugged into; fix the channel or the cabling")
    if problems.lines:
        raise ProfileError(problems.lines)
