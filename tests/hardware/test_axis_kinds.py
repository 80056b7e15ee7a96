"""What the controller reports at connection against what the profile says:
each axis's kind against its channel's sensor type (GST), its channel against
the controller's channel count; and speeds that the MCS would take as
"speed control off" never sent (issue 19)."""

from __future__ import annotations

import tomllib

import pytest

from fibrobot_core.cli import main
from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import LimitError, ProfileError
from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.axes import LinearAxis, SoftLimits
from fibrobot_core.hardware.profile import builtin_profile, profile_from_mapping
from fibrobot_core.sim import mcs_simulator
from fibrobot_core.sim.devices import SimulatedDevices
from tests.hardware.conftest import simulated_unit


def fibrobot2() -> dict:
    return tomllib.loads(builtin_profile("dry-fiber").read_text(encoding="utf-8"))


def swapped_rotary() -> dict:
    """The rotary stage's and stage y's channels exchanged: a wiring mistake the
    profile alone cannot show (each name has the right kind)."""
    data = fibrobot2()
    data["axes"]["rotary"]["channel"], data["axes"]["stage.y"]["channel"] = 4, 5
    return data


def test_a_rotary_axis_on_a_linear_channel_is_refused_at_connection():
    profile = profile_from_mapping(swapped_rotary(), "swapped.toml")  # offline, nothing shows
    with pytest.raises(ProfileError) as info:
        SimulatedDevices.open(profile)
    lines = str(info.value).splitlines()
    assert len(lines) == 2, lines
    (rotary,) = [line for line in lines if "axes.rotary" in line]
    (stage_y,) = [line for line in lines if "stage.y" in line]
    assert "swapped.toml: axes.rotary: kind = 'rotary'" in rotary
    assert "mcs1 channel 4 reports sensor type 1 (S, linear)" in rotary
    assert "swapped.toml: axes.\"stage.y\": kind = 'linear'" in stage_y
    assert "mcs1 channel 5 reports sensor type 2 (SR, rotary)" in stage_y


def test_the_simulator_reports_what_is_mounted_not_what_the_profile_says():
    """The simulator's sensors come from its own description of the mounted
    positioners: a profile that calls channel 5 linear does not make it so."""
    sim = mcs_simulator.default_unit(1, VirtualClock())
    assert [sim.handle(f":GST{ch}\n".encode()) for ch in range(6)] == [
        f":ST{ch},1\n".encode() for ch in range(5)] + [b":ST5,2\n"]
    assert mcs_simulator.MOUNTED[1][5] == mcs_simulator.ROTARY


def test_a_channel_the_controller_lacks_is_refused_at_connection():
    data = fibrobot2()
    data["axes"]["W.z"]["channel"] = 12
    with pytest.raises(ProfileError, match=r'axes."W.z".channel = 12: controller mcs0 has 9 channels \(0 .. 8\)'):
        SimulatedDevices.open(profile_from_mapping(data, "P.toml"))


def test_an_axis_on_a_channel_without_a_sensor_is_refused(monkeypatch):
    mounted = dict(mcs_simulator.MOUNTED)
    mounted[1] = (mcs_simulator.NO_SENSOR, *mounted[1][1:])
    monkeypatch.setattr(mcs_simulator, "MOUNTED", mounted)
    with pytest.raises(ProfileError, match=r'axes."gripper.N": controller mcs1 channel 0 has no position sensor'):
        SimulatedDevices.open(profile_from_mapping(fibrobot2(), "P.toml"))


def test_rig_check_fails_for_a_rotary_axis_on_a_linear_channel(tmp_path, capsys):
    text = builtin_profile("dry-fiber").read_text(encoding="utf-8")
    for axis, before, after in (("stage.y", 4, 5), ("rotary", 5, 4)):
        line = f'"{axis}" = {{ controller = "mcs1", channel = '
        text = text.replace(f"{line}{before},", f"{line}{after},")
    path = tmp_path / "swapped.toml"
    path.write_text(text, encoding="utf-8")
    code = main(["rig-check", "--rig", str(path), "--data-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{path}: axes.rotary: kind = 'rotary'" in err and "Traceback" not in err
    assert all(line.startswith("fibrobot: error: ") for line in err.splitlines()), err


@pytest.mark.parametrize("code, kind", [(1, "linear"), (2, "rotary"), (8, "rotary"), (6, "linear"), (13, "rotary"),
                                        (0, None), (10, None), (999, None)])
def test_sensor_types_name_their_kind(code, kind):
    assert proto.sensor_kind(code) == kind
    assert str(code) in proto.sensor_name(code)


@pytest.mark.parametrize("speed", [0, 0.4, -5, float("nan"), float("inf"), 100_000_001])
def test_the_driver_never_sends_a_speed_the_controller_would_take_as_full_speed(speed):
    with simulated_unit(0) as (_clock, sim, ctl):
        before = len(sim.received)
        with pytest.raises(LimitError, match="channel 3: speed .* nm/s .* 1 .. 100000000"):
            ctl.set_speed(3, speed)
        assert len(sim.received) == before


def test_a_speed_that_rounds_to_zero_is_refused_and_the_old_one_kept():
    with simulated_unit(0) as (clock, sim, ctl):
        axis = LinearAxis("N.x", ctl, 0, SoftLimits(-10000, 10000), clock=clock, speed=1000.0)
        axis.apply_speed()
        with pytest.raises(LimitError, match="0.0004 nm/s|0.4 nm/s"):
            axis.set_speed(0.0004)  # 0.4 nm/s: would be sent as SCLS0,0 -- full speed
        assert axis.speed == 1000.0
        assert sim.channels[0].speed == 1_000_000.0
        axis.set_speed(0.001)  # 1 nm/s, the slowest the MCS takes
        assert sim.channels[0].speed == 1.0


def test_a_reconnected_controller_is_checked_again_and_gets_its_speeds_back():
    devices = SimulatedDevices.open(profile_from_mapping(fibrobot2(), "P.toml"))
    try:
        rig, sim = devices.rig, devices.units["mcs1"]
        sim.power_cycle()
        for ch in sim.channels:
            ch.speed = 0.0  # what a power-cycled MCS has: speed control off, full speed
        assert rig.reconnect("mcs1") == [0, 1, 2, 3, 4, 5]  # every channel lost its reference
        # (channels 6, 7: the force sensors, end effectors without a speed)
        assert [ch.speed for ch in sim.channels] == [500_000.0] * 3 + [1_000_000.0] * 2 + [30_000_000.0] + [0.0] * 2
        sim.channels[5].sensor = mcs_simulator.LINEAR  # another unit answers on the line
        with pytest.raises(ProfileError, match="axes.rotary: kind = 'rotary', but controller mcs1 channel 5"):
            rig.reconnect("mcs1")
    finally:
        devices.close()
