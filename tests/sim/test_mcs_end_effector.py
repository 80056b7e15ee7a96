"""The simulated MCS's end-effector channels: an SG-06-EX-type gripper driven by voltage
(MGOA/MGOR set it, GGO reads it back, GCT says end effector), its jaws following the voltage
through their own curve and stopped by what lies between them."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.sim.mcs_simulator import default_unit


def _ask(sim, line: str) -> str:
    return sim.handle(f":{line}\n".encode()).decode().strip()


@pytest.fixture
def unit():
    return default_unit(2, VirtualClock())


def test_an_end_effector_says_so_and_refuses_positioner_commands(unit):
    assert _ask(unit, "GCT0") == ":CT0,1"
    assert _ask(unit, "GCT3") == ":CT3,0"  # the XY stage's x: a positioner
    assert _ask(unit, "GST0") == ":E0,129"
    assert _ask(unit, "MPA0,1000,0") == ":E0,129"
    assert _ask(unit, "MGOA3,100,100") == ":E3,145"  # a gripper command to a positioner
    assert _ask(unit, "GGO0") == ":GO0,0"


def test_the_voltage_ramps_at_its_speed_and_the_jaws_follow(unit):
    open_nm = unit.channels[0].phys
    assert _ask(unit, "MGOA0,5000,10000") == ":E0,0"
    assert _ask(unit, "GS0") == ":S0,8"  # opening (ramping)
    unit.clock.sleep(0.25)
    assert _ask(unit, "GGO0") == ":GO0,2500"
    unit.clock.sleep(1.0)
    assert _ask(unit, "GGO0") == ":GO0,5000" and _ask(unit, "GS0") == ":S0,0"
    assert unit.channels[0].phys == pytest.approx(498_000.0)  # the jaws' own curve, not a straight line
    assert open_nm == pytest.approx(1_003_000.0)
    assert _ask(unit, "MGOR0,-1000,10000") == ":E0,0"
    unit.clock.sleep(1.0)
    assert _ask(unit, "GGO0") == ":GO0,4000"
    assert _ask(unit, "MGOA0,22501,100") == ":E0,7" and _ask(unit, "MGOA0,100,0") == ":E0,7"
    assert _ask(unit, "MGOR0,-4001,100") == ":E0,7"


def test_a_fiber_between_the_jaws_stops_them_while_the_voltage_goes_on(unit):
    ch = unit.channels[1]
    ch.obstacle = lambda frm, to: 30_000.0 if frm >= 30_000.0 > to else None
    settled = []
    unit.on_settled.append(lambda i, pos: settled.append((i, pos)))
    _ask(unit, "MGOA1,10000,20000")
    unit.clock.sleep(2.0)
    assert _ask(unit, "GGO1") == ":GO1,10000"  # the controller knows only the voltage
    assert ch.phys == 30_000.0 and ch.blocked
    assert settled == [(1, 30_000.0)]
    _ask(unit, "MGOA1,0,20000")
    unit.clock.sleep(1.0)
    assert _ask(unit, "GS1") == ":S1,0"
    assert ch.phys == pytest.approx(1_003_000.0) and not ch.blocked


def test_a_stop_holds_the_voltage_where_it_is(unit):
    _ask(unit, "MGOA2,10000,1000")
    unit.clock.sleep(1.0)
    assert _ask(unit, "S2") == ":E2,0"
    unit.clock.sleep(1.0)
    assert _ask(unit, "GGO2") == ":GO2,1000" and _ask(unit, "GS2") == ":S2,0"
