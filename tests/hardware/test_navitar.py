"""Navitar zoom/focus driver against its simulator."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import CommTimeout, LimitError, ProtocolError
from fibrobot_core.hardware import navitar as nav
from fibrobot_core.sim.navitar_simulator import NavitarSimulator
from fibrobot_core.sim.protocol_navsim import register, unregister


def test_frames_and_checksums():
    frame = nav.encode(0x10, 1234, write=True)
    assert frame == bytes([0xFF, 0x90, 0xD2, 0x04, 0x00, 0x00, (-(0xFF + 0x90 + 0xD2 + 0x04)) & 0xFF])
    assert sum(frame) % 256 == 0
    assert nav.decode(nav.encode(0x12, -5)) == (0x12, -5)
    with pytest.raises(ProtocolError, match="checksum"):
        nav.decode(frame[:6] + bytes([(frame[6] + 1) & 0xFF]))


def test_zoom_and_focus_through_the_simulator():
    clock = VirtualClock()
    sim = NavitarSimulator(clock)
    ctl = nav.NavitarController(register("nav", sim), zoom_motor=2)
    assert ctl.product_id() == nav.PRODUCT_ID
    ctl.set_zoom(2.0)
    assert not ctl.is_idle(2)
    clock.sleep(2)
    assert ctl.is_idle(2) and ctl.zoom() == pytest.approx(2.0)
    assert ctl.um_per_px() == pytest.approx(18970 * 0.58 / 2.0 / 2452)  # 2.24 µm/px at 2X (SPEC 8)
    with pytest.raises(LimitError, match="outside 0.58X .. 7X"):
        ctl.set_zoom(9.0)
    with pytest.raises(LimitError, match="outside 0 .. 26000"):
        ctl.move(1, 30000)
    ctl.close()
    unregister("nav")


def test_bad_frame_gets_no_reply_and_times_out():
    sim = NavitarSimulator(VirtualClock())
    ctl = nav.NavitarController(register("nav2", sim), timeout_s=0.01)
    ctl._port.write(b"\xff\x12\x00\x00\x00\x00\x00")  # wrong checksum: ignored
    assert sim.bad_frames == 1
    sim.handle = lambda frame: None  # a controller that stopped answering
    with pytest.raises(CommTimeout, match="no reply"):
        ctl.position(1)
    unregister("nav2")


def test_the_simulated_controller_powers_up_not_knowing_where_its_motors_are():
    """At power-up the count reads 0 wherever the motor was left: an unhomed zoom says 2X where it is not."""
    clock = VirtualClock()
    sim = NavitarSimulator(clock)
    ctl = nav.NavitarController(register("nav-up", sim))
    try:
        assert ctl.position(1) == 0 and ctl.position(2) == 0
        assert sim.physical_steps(1) == pytest.approx(11000) and sim.physical_steps(2) == pytest.approx(23000)
        assert ctl.needs_homing(1) and ctl.needs_homing(2)
        ctl.set_zoom(2.0)  # 9000 steps counted from wherever it was
        clock.sleep(2)
        assert ctl.zoom() == pytest.approx(2.0)  # what the count says ...
        assert sim.physical_steps(1) == pytest.approx(20000)  # ... and where the optics truly are: 5X
        assert ctl.table.zoom_at(sim.physical_steps(1)) == pytest.approx(5.0)
    finally:
        ctl.close()
        unregister("nav-up")


def test_homing_finds_the_home_sensor_and_the_counts_become_true():
    clock = VirtualClock()
    sim = NavitarSimulator(clock)
    ctl = nav.NavitarController(register("nav-home", sim))
    said = []
    try:
        homed = ctl.home_at_start("auto", clock=clock, timeout_s=30.0, say=said.append)
        assert homed == [1, 2]
        assert [m.homings for m in sim.motors.values()] == [1, 1]
        assert any("homing" in s and "zoom" in s for s in said) and any("homed" in s for s in said)
        ctl.set_zoom(2.0)
        clock.sleep(2)
        assert sim.physical_steps(1) == pytest.approx(ctl.position(1)) == pytest.approx(9000)
        assert ctl.table.zoom_at(sim.physical_steps(1)) == pytest.approx(2.0)
        # moved since: a restart of the application does not home again ("auto"); "always" does
        assert ctl.home_at_start("auto", clock=clock, timeout_s=30.0, say=said.append) == [2]  # focus still at 0
        assert ctl.home_at_start("never", clock=clock, timeout_s=30.0, say=said.append) == []
    finally:
        ctl.close()
        unregister("nav-home")


def test_homing_that_does_not_end_is_a_clear_error_and_the_motor_is_stopped():
    clock = VirtualClock()
    sim = NavitarSimulator(clock)
    sim.motors[1].speed_steps_s = 10.0  # a stalled motor: 11000 steps would take 18 minutes
    ctl = nav.NavitarController(register("nav-slow", sim))
    try:
        with pytest.raises(CommTimeout, match=r"motor 1 \(zoom\) did not finish homing within 5 s"):
            ctl.home_at_start("always", clock=clock, timeout_s=5.0, say=lambda s: None)
        assert sim.motors[1].phase == 0  # aborted: not left driving
    finally:
        ctl.close()
        unregister("nav-slow")
