"""The real MCS driver against the simulator: in-process (mcssim://) and TCP."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fibrobot_core.clock import VirtualClock
from fibrobot_core.errors import CommTimeout, ControllerError, Disconnected, LimitError, NotReferenced, ProtocolError
from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.axes import LinearAxis, RotaryAxis, SoftLimits
from fibrobot_core.hardware.mcs import RETRIES, McsController
from fibrobot_core.hardware.transport import LineTransport
from fibrobot_core.sim.mcs_simulator import Faults, default_unit
from fibrobot_core.sim.tcp_server import McsTcpServer
from tests.hardware.conftest import simulated_unit


@pytest.fixture
def rig():
    with simulated_unit(0) as unit:
        yield unit


def transcript(sim):
    return [(c.decode().strip(), r.decode().strip() if r else None) for c, r in sim.log]


def test_golden_startup_transcript(rig):
    _clock, sim, ctl = rig
    lines = transcript(sim)
    assert lines[:4] == [(":SCM0", ":E-1,0"), (":GNC", ":N9"), (":GST0", ":ST0,1"), (":GPPK0", ":PPK0,1")]
    assert ctl.n_channels == 9 and len(lines) == 2 + 2 * 9


@pytest.mark.parametrize("command, reply", [
    (b":GP0\n", b":P0,0\n"), (b":GS3\n", b":S3,0\n"), (b":MPA0,1000,0\n", b":E0,0\n"),
    (b":XYZ\n", b":E-1,2\n"), (b":MPA0,1000\n", b":E0,5\n"), (b":MPA0,1,2,3\n", b":E0,6\n"),
    (b":GP99\n", b":E99,154\n"), (b":MPA0,99999999999,0\n", b":E0,3\n"), (b"garbage\n", b":E-1,1\n"),
    (b":MPA0,20000000,0\n", b":E0,142\n"), (b":GA0\n", b":E0,143\n"),
])
def test_simulator_answers_like_the_controller(command, reply):
    sim = default_unit(0, VirtualClock(), referenced=True)
    assert sim.handle(command) == reply


def test_move_runs_at_the_set_speed_in_virtual_time(rig):
    clock, _sim, ctl = rig
    ctl.set_speed(0, 1_000_000)  # 1 mm/s
    ctl.move_absolute(0, 500_000)  # 0.5 mm
    clock.sleep(0.25)
    (state,) = ctl.poll([0])
    assert state.moving and state.position == pytest.approx(250_000, abs=1)
    clock.sleep(0.3)
    (state,) = ctl.poll([0])
    assert state.status == 3 and state.position == 500_000  # holding at the target


def test_controller_errors_are_named(rig):
    _clock, _sim, ctl = rig
    ctl.set_limits(0, -1000, 1000)
    with pytest.raises(ControllerError, match="147 \\(range limit reached\\) on channel 0") as exc:
        ctl.move_absolute(0, 5000)
    assert exc.value.code == 147 and exc.value.channel == 0


def test_protocol_parsing_by_the_command_sent():
    assert proto.parse_query(b":P3,-12\n", "GP", 3) == (-12,)
    assert proto.parse_query(b":N12\n", "GNC", None) == (12,)
    with pytest.raises(ProtocolError, match="another channel"):
        proto.parse_query(b":P4,1\n", "GP", 3)
    with pytest.raises(ProtocolError, match="garbled"):
        proto.parse_query(b":P\x07#0,1\n", "GP", 0)
    with pytest.raises(ControllerError, match="148"):
        proto.parse_query(b":E3,148\n", "GP", 3)
    assert proto.format_command("MPA", 0, -5, 60000) == b":MPA0,-5,60000\n"


def test_garbled_and_dropped_replies_are_retried_then_reported():
    with simulated_unit(0, timeout_s=0.02) as (_clock, sim, ctl):
        _garbled_and_dropped(sim, ctl)


def _garbled_and_dropped(sim, ctl):
    sim.faults = Faults(garble=1.0)
    with pytest.raises(ProtocolError):
        ctl.position(0)
    assert sum(c == b":GP0\n" for c, _ in sim.log) == 1 + RETRIES  # the first try and the retries
    sim.faults = Faults(drop_reply=1.0)
    with pytest.raises(CommTimeout, match="no reply"):
        ctl.status(0)
    sim.faults = Faults(drop_reply=1.0)
    n_before = len(sim.received)
    with pytest.raises(CommTimeout):
        ctl.move_relative(0, 1000)
    assert len(sim.received) == n_before + 1  # a relative move is never retried


def test_disconnect_is_reported(rig):
    _clock, sim, ctl = rig
    sim.faults = Faults(disconnect_after=len(sim.received))
    with pytest.raises(Disconnected, match="could not be reopened"):
        ctl.position(0)


def test_a_dropped_line_is_reopened_once_and_the_query_answered(rig):
    _clock, sim, ctl = rig
    sim.set_faults(Faults(disconnect_every=40))  # (more than the startup's commands)
    positions = [ctl.position(0) for _ in range(100)]  # the line drops at every 40th command
    assert positions == [positions[0]] * 100
    assert ctl.counts["reconnected"] >= 2


def test_transient_controller_errors_are_asked_again_but_others_are_not(rig):
    _clock, sim, ctl = rig
    sim.set_faults(Faults(error_reply=1.0))  # ":E-1,150" command not processable, every time
    with pytest.raises(ControllerError, match="150"):
        ctl.position(0)
    assert ctl.counts["retried"] == RETRIES
    sim.set_faults(Faults())
    n = len(sim.received)
    with pytest.raises(LimitError):  # refused by the axis before the wire
        LinearAxis("N.x", ctl, 0, SoftLimits(-5, 5), clock=_clock).move_to_um(100)
    assert len(sim.received) == n


def test_power_cycle_demands_referencing(rig):
    clock, sim, ctl = rig
    axis = LinearAxis("N.x", ctl, 0, SoftLimits(-5000, 5000), clock=clock)
    axis.move_to_um(100).wait()
    sim.power_cycle()
    assert axis.position_um() == 0
    with pytest.raises(NotReferenced, match="find the reference mark"):
        axis.move_to_um(50)
    ctl.find_reference(0)  # forward from 100 µm above the mark: to the end stop (10.5 mm) and back
    clock.sleep(5)
    assert not ctl.is_referenced(0) and ctl.status(0) == 7
    clock.sleep(7)
    assert ctl.is_referenced(0)
    assert axis.move_to_um(50).wait() == pytest.approx(50)


def test_axis_units_limits_and_status(rig):
    clock, sim, ctl = rig
    axis = LinearAxis("N.z", ctl, 2, SoftLimits(-1000, 3000), clock=clock, direction=-1, speed=1000)
    done = []
    status = axis.move_to_um(1234.5)
    status.add_callback(lambda s: done.append(s.target))
    assert status.wait() == pytest.approx(1234.5, abs=0.001)
    assert done == [1234.5]
    assert sim.received[-1] != b""
    assert any(c == b":MPA2,-1234500,60000\n" for c in sim.received)  # nm, with the axis direction
    with pytest.raises(LimitError, match="outside the soft limits -1000 .. 3000 µm"):
        axis.move_to_um(3000.5)
    with pytest.raises(LimitError):
        axis.move_by_um(float("nan"))


def test_rotary_axis_in_degrees():
    with simulated_unit(1) as (clock, sim, ctl):
        stage = RotaryAxis("rotary", ctl, 5, SoftLimits(-180, 180), clock=clock, speed=30)
        assert stage.move_to_deg(-37.25).wait() == pytest.approx(-37.25)
        assert any(c.startswith(b":MAA5,322750000,-1,") for c in sim.received)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["to", "by"]),
                          st.one_of(st.floats(-1e5, 1e5), st.sampled_from([float("nan"), float("inf")]))),
                max_size=12))
def test_no_call_sequence_sends_a_target_outside_the_soft_limits(moves):
    with simulated_unit(0) as (clock, sim, ctl):
        _run_moves(moves, clock, sim, ctl)


def _run_moves(moves, clock, sim, ctl):
    axis = LinearAxis("S.y", ctl, 4, SoftLimits(-2000, 2000), clock=clock)
    for kind, value in moves:
        try:
            (axis.move_to_um if kind == "to" else axis.move_by_um)(value).wait()
        except LimitError:
            pass
    for cmd in sim.received:
        if cmd.startswith(b":MPA"):
            target_nm = int(cmd.split(b",")[1])
            assert -2_000_000 <= target_nm <= 2_000_000
        assert not cmd.startswith(b":MPR")


def test_driver_over_tcp_loopback():
    clock = VirtualClock()
    sim = default_unit(0, clock, referenced=True)
    server = McsTcpServer(sim)
    server.start_in_thread()
    try:
        ctl = McsController(LineTransport(server.url, timeout_s=1.0))
        ctl.connect()
        assert ctl.n_channels == 9
        ctl.move_absolute(1, -2500)
        clock.sleep(1)
        assert ctl.position(1) == -2500
        ctl.transport.close()
    finally:
        server.shutdown()
        server.server_close()


def test_sim_serve_command_serves_the_real_driver(spawn):
    """In a child process; stopped by SIGTERM (what a background shell's pytest
    can send: it hands its children an ignored SIGINT), it exits 0."""
    import socket
    import subprocess
    import sys
    import time

    from tests.conftest import stop_process

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = spawn([sys.executable, "-m", "fibrobot_core.cli", "sim-serve", "--port", str(port)],
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert "listening on socket://127.0.0.1:" in proc.stdout.readline()
    ctl = McsController(LineTransport(f"socket://127.0.0.1:{port}", timeout_s=2.0))
    try:
        ctl.connect()
        assert ctl.n_channels == 9 and ctl.sensor_types[0] == 1  # unit 0, channel 0 linear
        ctl.move_absolute(0, 20_000)
        deadline = time.monotonic() + 5
        while ctl.status(0) in (4,) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert ctl.position(0) == 20_000
    finally:
        ctl.transport.close()
    proc.terminate()
    assert proc.wait(timeout=10) == 0
    assert "stopped" in proc.stdout.read()
    stop_process(proc)


def test_stop_all_jumps_ahead_of_a_busy_poll_loop():
    import threading
    import time

    sim = default_unit(0, VirtualClock(), referenced=True)
    server = McsTcpServer(sim)
    server.start_in_thread()
    ctl = McsController(LineTransport(server.url, timeout_s=1.0))
    ctl.connect()
    running = True

    def poll_loop():
        while running:
            ctl.poll(list(range(9)))

    pollers = [threading.Thread(target=poll_loop) for _ in range(3)]
    for t in pollers:
        t.start()
    time.sleep(0.1)
    n_before = len(sim.received)
    t0 = time.monotonic()
    assert ctl.stop_all() == []
    running = False
    for t in pollers:
        t.join()
    server.shutdown()
    server.server_close()
    lines = sim.received[n_before:]
    first = next(i for i, c in enumerate(lines) if c.startswith(b":S"))
    # the stops are consecutive lines on the wire: nothing queued got between them
    assert lines[first:first + 9] == [f":S{ch}\n".encode() for ch in range(9)]
    assert first <= 18  # at most the exchange that was on the line when stop_all was called
    assert sim.received_at[n_before + first] - t0 < 0.5  # generous: a check, not a benchmark


def test_simulated_serial_line_takes_the_time_its_bytes_need():
    import time

    with simulated_unit(0, timeout_s=1.0, options="?baud=9600", connect=False) as (_clock, sim, ctl):
        t0 = time.monotonic()
        ctl.connect()  # 20 exchanges of about 10 bytes each way
        elapsed = time.monotonic() - t0
        n_bytes = sum(len(c) + len(r) for c, r in sim.log)
        assert elapsed >= 0.9 * n_bytes * 10 / 9600 / 2  # full duplex: at least half the bytes' line time


def test_a_lost_line_met_by_two_threads_is_reopened_once(rig):
    """A stop from the UI thread and a query on the worker both meet the lost line: one reopening."""
    import threading

    _clock, sim, ctl = rig
    sim.set_faults(Faults(disconnect_every=10_000))
    ctl.transport._port._dead = True  # (the line just died under both)
    errors = []

    def run(fn):
        try:
            fn()
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(lambda: ctl.position(0),)),
               threading.Thread(target=run, args=(lambda: errors.extend(ctl.stop_all()),))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert errors == []
    assert ctl.counts["reconnected"] == 1
