"""A voltage gripper in the rig profile: gripper axes of kind "end-effector" with a calibrated
[gripper.voltage] table (openings increasing, values monotonic and within what MGOA takes, the
limits inside it), and, at connection, refused on a channel that reports a positioner -- and a
positioner's kind refused on an end-effector channel."""

from __future__ import annotations

import tomllib

import pytest

from fibrobot_core.errors import ProfileError
from fibrobot_core.hardware.grippers import ClosedLoopGripper, VoltageGripper
from fibrobot_core.hardware.profile import builtin_profile, profile_from_mapping
from fibrobot_core.sim.devices import SimulatedDevices


def fibrobot(mode: str) -> dict:
    return tomllib.loads(builtin_profile(mode).read_text(encoding="utf-8"))


def refused(data: dict) -> list[str]:
    with pytest.raises(ProfileError) as info:
        profile_from_mapping(data, "P.toml")
    return str(info.value).splitlines()


def test_fibrobot1_drives_its_grippers_by_voltage_and_fibrobot2_by_position():
    wet = SimulatedDevices.open(profile_from_mapping(fibrobot("wet"), "wet.toml"))
    dry = SimulatedDevices.open(profile_from_mapping(fibrobot("dry-fiber"), "dry.toml"))
    try:
        assert all(isinstance(g, VoltageGripper) for g in wet.rig.grippers.values())
        assert all(isinstance(g, ClosedLoopGripper) for g in dry.rig.grippers.values())
        assert "gripper.N" not in wet.rig.axes  # an end effector is no positioner axis
        assert wet.rig.positions()["gripper.N"] == pytest.approx(1000.0)  # read back through GGO
    finally:
        wet.close()
        dry.close()


def test_an_end_effector_gripper_needs_its_calibration_table():
    data = fibrobot("wet")
    del data["gripper"]["voltage"]
    lines = refused(data)
    assert len(lines) == 1 and "kind = 'end-effector' (a gripper driven by voltage) needs [gripper.voltage]" in lines[0]
    data = fibrobot("dry-fiber")
    data["gripper"]["voltage"] = {"opening_um": [0, 1000], "value": [9000, 0]}
    assert "no gripper axis has kind = 'end-effector'" in refused(data)[0]


@pytest.mark.parametrize(("table", "says"), [
    ({"opening_um": [0, 500, 1000], "value": [9000, 9500, 0]}, "gripper.voltage.value = [9000, 9500, 0]: must be "
                                                                "monotonic"),
    ({"opening_um": [0, 1000, 500], "value": [9000, 5000, 0]}, "gripper.voltage.opening_um = [0, 1000, 500]: must "
                                                                "increase"),
    ({"opening_um": [0, 1000], "value": [30000, 0]}, "gripper.voltage.value[0] = 30000 1/100 V: out of range 0 .. "
                                                      "22500"),
    ({"opening_um": [0, 500, 1000], "value": [9000, 0]}, "3 openings but 2 values"),
    ({"opening_um": [0, 1000], "value": [9000, 0], "volts": 1}, "unknown key 'volts'"),
    ({"opening_um": [0, 1000]}, "missing 'value'"),
])
def test_a_calibration_table_that_cannot_be_one_is_refused_naming_its_key(table, says):
    data = fibrobot("wet")
    data["gripper"]["voltage"] = table
    lines = refused(data)
    assert len(lines) == 1 and says in lines[0], lines


def test_a_voltage_gripper_cannot_be_sent_outside_its_calibrated_openings():
    data = fibrobot("wet")
    data["axes"]["gripper.S"]["limits"] = [0, 1200]
    lines = refused(data)
    assert len(lines) == 1 and 'axes."gripper.S".limits = [0, 1200]: outside the calibrated openings 0 .. 1000 µm' \
        in lines[0], lines
    data = fibrobot("wet")
    data["axes"]["N.x"]["kind"] = "end-effector"
    assert "N.x is manipulator N's x axis, a linear axis" in refused(data)[0]


def test_an_open_loop_gripper_on_a_positioner_channel_is_refused_at_connection_and_vice_versa():
    data = fibrobot("wet")
    data["controllers"][1]["sim_unit"] = 1  # Fibrobot II's unit: SG-1730-M positioners on channels 0-2
    with pytest.raises(ProfileError) as info:
        SimulatedDevices.open(profile_from_mapping(data, "wet.toml"))
    lines = str(info.value).splitlines()
    assert len(lines) == 3 and "kind = 'end-effector', but controller mcs1 channel 0 reports a positioner" in lines[0]
    data = fibrobot("dry-fiber")
    data["controllers"][1]["sim_unit"] = 2  # Fibrobot I's unit: end effectors on channels 0-2
    with pytest.raises(ProfileError) as info:
        SimulatedDevices.open(profile_from_mapping(data, "dry.toml"))
    lines = str(info.value).splitlines()
    assert len(lines) == 3 and "channel 0 is an end effector (a gripper driven by voltage, no sensor)" in lines[0]
