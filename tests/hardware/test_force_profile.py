"""The rig profile's [[force_sensors]]: every mistake one line naming the key and what to give, found
in one pass; and, at connection, a sensor's channel against what the controller reports."""

from __future__ import annotations

import tomllib

import pytest

from fibrobot_core.errors import ProfileError
from fibrobot_core.hardware.profile import builtin_profile, profile_from_mapping
from fibrobot_core.hardware.profile_force import DaqForceSpec, McsForceSpec, SimulatedForceSpec
from fibrobot_core.sim.devices import SimulatedDevices


def fibrobot2() -> dict:
    return tomllib.loads(builtin_profile("dry-fiber").read_text(encoding="utf-8"))


def problems(data: dict) -> list[str]:
    with pytest.raises(ProfileError) as info:
        profile_from_mapping(data, "P.toml")
    return info.value.problems


def test_the_builtin_profile_reads_its_force_sensors():
    profile = profile_from_mapping(fibrobot2(), "P.toml")
    w, s, rx, ry = profile.force_sensors
    assert (rx.attached_to, ry.attached_to) == ("reference x", "reference y")  # the reference on the stage
    assert w == McsForceSpec(name="W force", attached_to="W", controller="mcs1", channel=6, range_uN=20_000.0,
                             max_rate_hz=100.0, simulated=SimulatedForceSpec(0.5, 0.02, 40.0))
    assert (s.attached_to, s.channel, s.range_uN) == ("S", 7, 200_000.0)
    data = fibrobot2()
    del data["force_sensors"], data["force_reference"]
    assert profile_from_mapping(data, "P.toml").force_sensors == ()


def test_a_daq_sensor_reads_its_keys():
    data = fibrobot2()
    data["force_sensors"][1] = {"name": "S force", "kind": "daq", "attached_to": "S", "device": "Dev1",
                                "channel": "ai0", "sensitivity_uN_per_V": -5000, "range_uN": 1e5, "max_rate_hz": 1e3}
    profile = profile_from_mapping(data, "P.toml")
    spec = profile.force_sensors[1]
    assert isinstance(spec, DaqForceSpec) and spec.physical_channel == "Dev1/ai0" and spec.offset_V == 0.0
    assert not profile.simulated and profile.partly_simulated  # a real DAQ on a simulated rig


@pytest.mark.parametrize("change, expected", [
    (lambda f: f[0].update(attached_to="X"),
     "P.toml: force_sensors[0].attached_to = 'X': no gripper 'X' in this profile; its grippers (axes "
     "gripper.<name>): N, S, W; or a probe not on a gripper: \"probe\" or \"probe <name>\"; or a reference on "
     "the stage: \"reference\" or \"reference <axis>\""),
    (lambda f: f[0].update(attached_to="w"), "force_sensors[0].attached_to = 'w': no gripper 'w' in this profile "
                                             "(did you mean 'W'?)"),
    (lambda f: f[0].pop("kind"), "P.toml: force_sensors[0]: kind missing: give \"mcs\" (a sensor on an MCS "
                                 "end-effector channel: controller, channel) or \"daq\""),
    (lambda f: f[0].update(kind="mcx"), "force_sensors[0]: kind = 'mcx' (did you mean 'mcs'?): give \"mcs\""),
    (lambda f: f[0].update(rnage_uN=5), "P.toml: force_sensors[0]: unknown key 'rnage_uN' (did you mean "
                                        "'range_uN'?); known: attached_to, channel, controller, kind"),
    (lambda f: f[0].pop("range_uN"), "P.toml: force_sensors[0]: missing 'range_uN' (µN)"),
    (lambda f: f[0].update(range_uN=0), "P.toml: force_sensors[0].range_uN = 0 µN: out of range: above 0, at most "
                                        "10000000 µN"),
    (lambda f: f[0].update(range_uN="20 mN"), "force_sensors[0].range_uN = '20 mN': expected a number (µN), got a "
                                              "string"),
    (lambda f: f[0].update(max_rate_hz=float("nan")),
     "force_sensors[0].max_rate_hz = nan Hz: not a finite number; give above 0, at most 100000 Hz"),
    (lambda f: f[0].update(channel=0), "force_sensors[0].channel = 0: channel 0 of mcs1 is axis gripper.N's already"),
    (lambda f: f[1].update(channel=6), "force_sensors[1].channel = 6: channel 6 of mcs1 is force sensor W force's "
                                       "already"),
    (lambda f: f[0].update(controller="mcs3"), "force_sensors[0].controller = 'mcs3': no such controller (did you "
                                               "mean 'mcs1'?); the profile's: mcs0, mcs1"),
    (lambda f: f[1].update(attached_to="W"), "force_sensors[1].attached_to = 'W': W force is on W already (one "
                                             "force sensor per gripper or probe)"),
    (lambda f: f[1].update(name="W force"), "force_sensors[1].name = 'W force': force_sensors[0] has that name"),
    (lambda f: f[0]["simulated"].update(noise=1), "force_sensors[0].simulated: unknown key 'noise' (did you mean "
                                                  "'noise_uN'?)"),
    (lambda f: f[0]["simulated"].update(noise_uN=-1), "force_sensors[0].simulated.noise_uN = -1 µN: out of range"),
    (lambda f: f[0].update(kind="daq"), "P.toml: force_sensors[0]: unknown key 'controller'"),
    (lambda f: f[0].update(kind="daq", controller=None) or f[0].pop("controller"),
     "force_sensors[0].channel = 6: expected a string, got a whole number"),
])
def test_a_malformed_force_sensor_is_one_line_naming_the_key(change, expected):
    data = fibrobot2()
    change(data["force_sensors"])
    lines = problems(data)
    assert any(expected in line for line in lines), lines


def test_daq_keys_are_checked():
    data = fibrobot2()
    del data["force_reference"]  # (its sensors are replaced here)
    data["force_sensors"] = [{"name": "p", "kind": "daq", "attached_to": "probe 2", "device": "", "channel": "ai0",
                              "sensitivity_uN_per_V": 0, "offset_V": 12, "range_uN": 10, "max_rate_hz": 10},
                             {"name": "q", "kind": "daq", "attached_to": "probe", "device": "sim", "channel": "ai0",
                              "sensitivity_uN_per_V": 10, "range_uN": 10, "max_rate_hz": 10},
                             {"name": "r", "kind": "daq", "attached_to": "probe 3", "device": "sim", "channel": "ai0",
                              "sensitivity_uN_per_V": 10, "range_uN": 10, "max_rate_hz": 10}]
    lines = problems(data)
    assert "P.toml: force_sensors[0].device = '': empty; give the device as NI MAX names it (\"Dev1\"), or \"sim\"" \
        in lines
    assert "P.toml: force_sensors[0].sensitivity_uN_per_V = 0: must not be 0: the µN one volt stands for (the " \
           "sensor's data sheet, or measured with a weight)" in lines
    assert "P.toml: force_sensors[0].offset_V = 12 V: out of range -10 .. 10 V" in lines
    assert "P.toml: force_sensors[2].channel = 'ai0': force sensor q is on sim/ai0 already" in lines
    assert len(lines) == 4, lines


def test_force_sensors_must_be_a_list_of_tables():
    data = fibrobot2()
    data["force_sensors"] = {"name": "W force"}
    assert problems(data) == ["P.toml: force_sensors = {...}: expected a list of [[force_sensors]] tables, got a "
                              "table"]


def test_at_connection_the_channel_must_be_an_end_effector():
    data = fibrobot2()
    data["force_sensors"][0]["channel"] = 12
    with pytest.raises(ProfileError, match=r"force_sensors\[0\].channel = 12: controller mcs1 has 8 channels "
                                           r"\(0 .. 7\)"):
        SimulatedDevices.open(profile_from_mapping(data, "P.toml"), reference=False)
    data = fibrobot2()
    data["force_sensors"][0]["controller"] = "mcs0"
    data["force_sensors"][0]["channel"] = 9
    with pytest.raises(ProfileError, match=r"force_sensors\[0\].channel = 9: controller mcs0 has 9 channels"):
        SimulatedDevices.open(profile_from_mapping(data, "P.toml"), reference=False)


def test_the_builtin_profile_reads_its_reference_force_sensor():
    ref = profile_from_mapping(fibrobot2(), "P.toml").force_reference
    assert ref.sensors == ("reference x", "reference y") and ref.stiffness_N_per_m == 200_000.0
    assert set(ref.approach_um) == {"N", "S", "W"} and ref.stage_um == (0.0, 6000.0)
    data = fibrobot2()
    del data["force_reference"]
    assert profile_from_mapping(data, "P.toml").force_reference is None


@pytest.mark.parametrize("change, expected", [
    (lambda r: r.update(sensors=["W force"]), "P.toml: force_reference.sensors = 'W force': it is attached to 'W': "
                                              "a reference's sensors are attached to \"reference\""),
    (lambda r: r.update(sensors=["ref x"]), "force_reference.sensors = 'ref x': no [[force_sensors]] entry of that "
                                            "name"),
    (lambda r: r.pop("stiffness_N_per_m"), "P.toml: force_reference: missing 'stiffness_N_per_m' (N/m)"),
    (lambda r: r["approach"].update(Q=[0, 0, 0]), "force_reference.approach.Q = [0, 0, 0]: no manipulator 'Q'"),
    (lambda r: r["approach"].update(N=[0, 0]), "force_reference.approach.N = [0, 0]: expected [x, y, z] in µm"),
    (lambda r: r["simulated"].update(axes_deg=[0]), "force_reference.simulated.axes_deg = [0]: give one axis per "
                                                    "sensor (2)"),
    (lambda r: r.update(push_um=0), "force_reference.push_um = 0 µm: out of range"),
])
def test_a_reference_mistake_is_one_line_naming_the_key(change, expected):
    data = fibrobot2()
    change(data["force_reference"])
    found = problems(data)
    assert any(expected in line for line in found), found
