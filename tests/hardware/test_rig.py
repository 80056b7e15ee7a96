"""The rig from its profile: axes by name, manipulators with keep-out zones, stop-all."""

from __future__ import annotations

from pathlib import Path

import pytest

from fibrobot_core.errors import LimitError, ParameterError, ProfileError
from fibrobot_core.hardware.profile import load_profile, profile_from_mapping
from fibrobot_core.hardware.rig import Rig
from fibrobot_core.sim.devices import SimulatedDevices


@pytest.fixture
def devices():
    d = SimulatedDevices.open(load_profile())
    yield d
    d.close()


@pytest.fixture
def rig(devices):
    return devices.rig


def test_default_profile_builds_the_fibrobot2_rig(rig):
    assert len(rig.axes) == 15
    assert set(rig.manipulators) == {"N", "S", "W"}
    assert rig.axes["rotary"].unit == "deg"
    pos = rig.positions()
    assert set(pos) == set(rig.axes)
    lift = rig.profile.reference_raise_z_um  # referenced at opening: every mark reads 0, the Z axes raised from it
    assert all(v == pytest.approx(lift if name.endswith(".z") else 0.0) for name, v in pos.items())


def test_manipulator_refuses_keep_out_and_limits_before_moving(rig, devices):
    n = rig.manipulators["N"]
    sim = devices.units["mcs0"]
    before = len(sim.received)
    with pytest.raises(LimitError, match="keep-out zone"):
        n.move_to_um((0.0, 0.0, -9500.0))
    with pytest.raises(LimitError, match="N.y: target 12000 µm is outside the soft limits"):
        n.move_to_um((0.0, 12000.0, 0.0))
    with pytest.raises(LimitError, match="three finite numbers"):
        n.move_to_um((0.0, float("nan"), 0.0))
    assert len(sim.received) == before  # nothing reached the controller
    for status in n.move_to_um((100.0, -200.0, 300.0)):
        status.wait()
    assert n.position_um() == pytest.approx((100.0, -200.0, 300.0))


def test_stop_all_stops_every_controller_and_reports_events(rig, devices):
    seen = []
    rig.events.positions.connect(lambda p: seen.append(p))
    rig.axes["W.x"].move_to_um(5000)
    rig.axes["rotary"].move_to_deg(90)
    assert rig.stop_all() == []
    for name, sim in devices.units.items():
        stops = [c for c in sim.received if c.startswith(b":S") and c[2:3].isdigit()]
        assert len(stops) == len(sim.channels), name
    rig.clock.sleep(10)
    pos = rig.positions()
    assert pos["W.x"] == 0 and pos["rotary"] == 0  # stopped where they were (virtual time had not advanced)
    assert seen and seen[-1] == pos


@pytest.mark.parametrize("patch, message", [
    ({"controllers": []}, "no \\[\\[controllers\\]\\]"),
    ({"axes": {"a": {"controller": "nope", "channel": 0, "limits": [0, 1]}}}, "no such controller"),
    ({"axes": {"a": {"controller": "c", "channel": 0, "limits": [5, 1]}}}, "low must be below high"),
    ({"axes": {"a": {"controller": "c", "channel": 0, "limits": [0, 1], "kind": "spin"}}}, "allowed linear, rotary"),
    ({"axes": {"a": {"controller": "c", "channel": 0, "limits": [0, 1]},
               "b": {"controller": "c", "channel": 0, "limits": [0, 1]}}}, "one axis per channel"),
    ({"colour": "red"}, "unknown key 'colour'"),
    ({"layout": "side"}, "allowed stereo, top"),
    ({"layout": "top", "cameras": [{"name": "a"}, {"name": "b"}]}, "needs 1 camera"),
    ({"cameras": [{"name": "c1", "source": "genicam"}, {"name": "c2"}]}, "needs its serial number"),
    ({"cameras": [{"name": "c1", "source": "replay"}, {"name": "c2"}]}, "needs path"),
    ({"cameras": [{"name": "c1", "source": "usb"}, {"name": "c2"}]}, "allowed sim, genicam, replay"),
    ({"optics": {"zoom_steps": [0, 100], "zoom_factors": [2.0, 1.0]}}, "must increase"),
    ({"optics": {"zoom_motor": 3}}, "must be one of 1, 2"),
    ({"optics": {"focus": 1}}, "unknown key 'focus'"),
    ({"marker": {"pitch_um": 50}}, "the dots touch"),
    ({"gripper": {"tip_width_um": -5}}, "tip_width_um = -5"),
])
def test_malformed_profiles_name_the_field(patch, message):
    data = {"name": "t", "controllers": [{"name": "c", "url": "sim", "sim_unit": 0}], "axes": {}}
    data.update(patch)
    with pytest.raises(ProfileError, match=message):
        profile_from_mapping(data)


def test_the_hardware_layer_alone_refuses_the_simulators_devices():
    with pytest.raises(ParameterError, match='controller mcs0: url = "sim" is the built-in simulator'):
        Rig.open(load_profile())


def test_the_simulators_lines_go_when_its_rig_closes():
    d = SimulatedDevices.open(load_profile())
    lines = d.open_lines()
    assert len(lines) == 4  # two MCS units, the optics and the LED controller
    d.close()
    assert d.open_lines() == []


def test_grippers_stage_and_lights(rig):
    g = rig.grippers["N"]
    g.open_to_um(600).wait()
    assert g.opening_um() == pytest.approx(600)
    g.close().wait()
    assert g.opening_um() == pytest.approx(0)
    with pytest.raises(LimitError, match="outside the soft limits 0 .. 1000"):
        g.open_to_um(1200)
    with pytest.raises(LimitError, match="stage.y"):
        rig.xy_stage.move_to_um((100.0, 99999.0))
    for s in rig.xy_stage.move_to_um((1500.0, -700.0)):
        s.wait()
    assert rig.xy_stage.position_um() == pytest.approx((1500.0, -700.0))
    rig.calibration_light.set_intensity_percent(80)
    assert rig.calibration_light.on and not rig.backlight.on
    with pytest.raises(LimitError, match="0 .. 100 %"):
        rig.backlight.set_intensity_percent(150)


def test_faults_set_on_the_simulator_url():
    from fibrobot_core.errors import CommTimeout, Disconnected
    from fibrobot_core.hardware.transport import LineTransport
    from tests.hardware.conftest import simulated_unit

    with simulated_unit(0, timeout_s=0.01, options="?drop=1.0", connect=False) as (_clock, sim, ctl):
        with pytest.raises(CommTimeout):
            ctl.connect()
        assert sim.faults.drop_reply == 1.0
        with pytest.raises(Disconnected, match="unknown mcssim:// option 'dorp'"):
            LineTransport(ctl.transport.url.replace("?drop=1.0", "?dorp=1"), timeout_s=0.01)


def test_rig_check_command_reports_every_axis(capsys, tmp_path):
    from fibrobot_core.cli import main

    assert main(["rig-check"]) == 0
    out = capsys.readouterr().out
    assert "rig: Fibrobot II (simulated)" in out and "all referenced" in out
    assert out.count(" µm ") + out.count(" deg ") >= 15
    root = Path(__file__).resolve().parents[2]
    assert main(["rig-check", "--rig", str(root / "fibrobot_core" / "hardware" / "rigs" / "fibrobot1_sim.toml")]) == 0
    assert "Fibrobot I (simulated)" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nlayout = "top"\n[optics]\nenabled = false\n'
                   '[[cameras]]\nname = "top"\nsource = "replay"\npath = "frames/*.png"\n'
                   '[[controllers]]\nname = "c"\nurl = "socket://127.0.0.1:1"\n')
    assert main(["rig-check", "--rig", str(bad)]) == 3  # a device fault (docs/cli.md's exit statuses)
    assert "cannot open socket://127.0.0.1:1" in capsys.readouterr().err
