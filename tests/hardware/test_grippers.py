"""Grippers that hold: a closed-loop jaw blocked by a fiber stops, is re-targeted where it stands
and holds there; an empty close is told apart; the voltage gripper (an end effector without a
sensor) opens, closes and reads back through MGOA/GGO -- all through the real driver against the
simulated controller."""

from __future__ import annotations

import pytest

from fibrobot_core.errors import LimitError, ParameterError
from fibrobot_core.hardware.axes import LinearAxis, MoveStopped, SoftLimits
from fibrobot_core.hardware.grippers import (
    ClosedLoopGripper,
    GripParams,
    OpeningTable,
    VoltageGripper,
    wait_grips,
)
from tests.hardware.conftest import simulated_unit


def _contact_at(nm: float):
    """A fiber between the jaws: a closing jaw meets it at ``nm`` of opening."""
    return lambda frm, to: nm if frm >= nm > to else None


@pytest.fixture
def jaws():
    with simulated_unit(1) as (clock, sim, ctl):
        grippers = [ClosedLoopGripper(m, LinearAxis(f"gripper.{m}", ctl, k, SoftLimits(0.0, 1000.0), clock=clock,
                                                    speed=500.0)) for k, m in enumerate("NSW")]
        for g in grippers:
            g.axis.apply_speed()
            g.open_to_um(250.0).wait()
        yield clock, sim, grippers


def test_a_jaw_blocked_by_a_fiber_stops_is_retargeted_and_holds(jaws):
    clock, sim, (n, _s, _w) = jaws
    sim.channels[0].obstacle = _contact_at(27_000.0)
    t0, sent = clock.now(), len(sim.received)
    result = n.close().wait()
    assert result.held and result.stopped == "blocked" and not result.empty
    assert result.opening_um == pytest.approx(27.0, abs=0.01)
    moves = [c for c in sim.received[sent:] if c.startswith(b":MPA0,")]
    assert moves == [b":MPA0,0,60000\n", b":MPA0,27000,60000\n"]  # the close, then the new target where it stands
    ch = sim.channels[0]
    assert sim.handle(b":GS0\n") == b":S0,3\n" and not ch.blocked  # holding there, no longer pushing
    assert clock.now() - t0 < (250 - 27) / 500 + 0.3  # noticed within the stall window, not at a timeout


def test_an_empty_close_reaches_the_closed_position_and_says_nothing_is_held(jaws):
    _clock, _sim, (n, _s, _w) = jaws
    result = n.close().wait()
    assert result.held is False and result.empty and result.stopped == "closed"
    assert result.opening_um == pytest.approx(0.0, abs=0.01)
    assert "nothing between the jaws" in result.describe()


def test_the_close_goes_no_further_than_the_expected_width_less_the_squeeze_margin(jaws):
    _clock, sim, (n, s, _w) = jaws
    sim.channels[0].obstacle = _contact_at(12_000.0)  # a fiber much thinner than expected: never met
    sim.channels[1].obstacle = _contact_at(27_000.0)
    grips = wait_grips([n.close(expected_width_um=40.0), s.close(expected_width_um=30.0)])
    assert grips[0].stopped == "width" and grips[0].held is False
    assert grips[0].opening_um == pytest.approx(30.0, abs=0.01)  # 40 less the 10 µm squeeze margin
    assert "nothing met down to 30.0" in grips[0].describe()
    assert grips[1].held and grips[1].opening_um == pytest.approx(27.0, abs=0.01)
    with pytest.raises(LimitError, match="gripper N: expected width must be a positive number"):
        n.close(expected_width_um=float("nan"))


def test_a_stop_during_a_close_is_not_a_grip(jaws):
    clock, _sim, (n, _s, _w) = jaws
    closing = n.close()
    clock.sleep(0.1)
    n.axis.controller.stop_all()
    with pytest.raises(MoveStopped, match="gripper N: the close was stopped"):
        closing.wait()


def test_stall_settings_that_would_see_a_free_jaw_as_blocked_are_refused(jaws):
    _clock, _sim, (n, _s, _w) = jaws
    slow = ClosedLoopGripper("N", n.axis, params=GripParams(stall_um=20.0, stall_ms=100.0))
    with pytest.raises(ParameterError, match="it would look blocked"):
        slow.close()


TABLE = OpeningTable(opening_um=(0.0, 250.0, 500.0, 750.0, 1000.0), value=(9960, 7530, 5010, 2520, 20))


def test_the_voltage_gripper_opens_closes_and_reads_back_through_its_table():
    with simulated_unit(2) as (clock, sim, ctl):
        assert ctl.end_effectors == {0, 1, 2, 6, 7} and ctl.sensor_types[3] == 1  # (6, 7: force sensors)
        g = VoltageGripper("N", ctl, 0, TABLE, clock=clock, speed_um_s=500.0)
        assert g.opening_um() == pytest.approx(1000.0, abs=1.0)  # at rest: no voltage, open
        assert g.open_to_um(500.0).wait() == pytest.approx(500.0, abs=0.01)
        assert sim.handle(b":GGO0\n") == b":GO0,5010\n"
        assert sim.channels[0].phys / 1000 == pytest.approx(500.0, abs=5.0)  # the jaws' own curve, close by
        sim.channels[0].obstacle = _contact_at(24_000.0)
        result = g.close().wait()
        assert result.held is None and result.stopped == "open-loop" and result.opening_um == 0.0
        assert sim.channels[0].phys == 24_000.0  # the jaws sit on the fiber; the driver cannot know
        sent = len(sim.received)
        with pytest.raises(LimitError, match="gripper N: target 1200 µm is outside"):
            g.open_to_um(1200.0)
        assert len(sim.received) == sent  # refused before anything was sent
        assert any(c.startswith(b":MGOA0,9960,") for c in sim.received)


def test_a_calibration_table_that_is_not_monotonic_or_out_of_range_is_refused():
    with pytest.raises(ParameterError, match="must be monotonic"):
        OpeningTable(opening_um=(0.0, 500.0, 1000.0), value=(9000, 9500, 100))
    with pytest.raises(ParameterError, match="must increase"):
        OpeningTable(opening_um=(0.0, 0.0, 1000.0), value=(9000, 5000, 100))
    with pytest.raises(ParameterError, match="within 0 .. 22500"):
        OpeningTable(opening_um=(0.0, 1000.0), value=(30000, 100))
    with pytest.raises(LimitError, match="outside the calibrated table"):
        TABLE.value_for(-5.0)
