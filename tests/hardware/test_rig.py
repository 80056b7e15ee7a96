"""The rig from its profile: axes by name, manipulators with keep-out zones, stop-all."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import LimitError, ParameterError
from fibrobot_core.hardware.profile import load_profile, profile_from_mapping
from fibrobot_core.hardware.rig import Rig


@pytest.fixture
def rig():
    r = Rig.open(load_profile())
    yield r
    r.close()


def test_default_profile_builds_the_fibrobot2_rig(rig):
    assert len(rig.axes) == 15
    assert set(rig.manipulators) == {"N", "S", "W"}
    assert rig.axes["rotary"].unit == "deg"
    pos = rig.positions()
    assert set(pos) == set(rig.axes) and all(v == 0 for v in pos.values())


def test_manipulator_refuses_keep_out_and_limits_before_moving(rig):
    n = rig.manipulators["N"]
    sim = rig.simulators["mcs0"]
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


def test_stop_all_stops_every_controller_and_reports_events(rig):
    seen = []
    rig.events.positions.connect(lambda p: seen.append(p))
    rig.axes["W.x"].move_to_um(5000)
    rig.axes["rotary"].move_to_deg(90)
    assert rig.stop_all() == []
    for name, sim in rig.simulators.items():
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
               "b": {"controller": "c", "channel": 0, "limits": [0, 1]}}}, "used twice"),
    ({"colour": "red"}, "unknown key 'colour'"),
])
def test_malformed_profiles_name_the_field(patch, message):
    data = {"name": "t", "controllers": [{"name": "c", "url": "sim", "sim_unit": 0}], "axes": {}}
    data.update(patch)
    with pytest.raises(ParameterError, match=message):
        profile_from_mapping(data)
