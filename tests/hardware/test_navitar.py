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
