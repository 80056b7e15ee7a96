"""The polling worker: snapshots, disconnect, reconnect, power cycle."""

from __future__ import annotations

import threading
import time

from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.poller import ControllerWorker
from fibrobot_core.hardware.transport import LineTransport
from fibrobot_core.sim.clock import VirtualClock
from fibrobot_core.sim.mcs_simulator import Faults, default_unit
from fibrobot_core.sim.protocol_mcssim import register, unregister


def wait_for(predicate, seconds=5.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def test_worker_polls_survives_a_disconnect_and_reports_a_power_cycle():
    clock = VirtualClock()
    sim = default_unit(0, clock)
    url = register("poller", sim)
    ctl = McsController(LineTransport(url, timeout_s=0.05))
    ctl.connect()
    worker = ControllerWorker("mcs0", ctl, moving_interval_s=0.005, idle_interval_s=0.005, backoff_s=(0.01, 0.05))
    snapshots, links, errors = [], [], []
    lock = threading.Lock()
    worker.states.connect(lambda s: snapshots.append(s))
    worker.connection_changed.connect(lambda up: links.append(up))
    worker.error.connect(lambda m: errors.append(m))
    worker.start()
    try:
        assert wait_for(lambda: len(snapshots) >= 3)
        assert [s.channel for s in snapshots[-1]] == list(range(9))
        with lock:
            sim.faults = Faults(disconnect_after=len(sim.received))
        assert wait_for(lambda: False in links)
        assert any("connection lost" in e for e in errors)
        sim.power_cycle()
        sim.faults = Faults()  # the line comes back
        assert wait_for(lambda: links[-1:] == [True])
        assert worker.needs_reference == list(range(9))
        assert any("lost their reference" in e for e in errors)
        n = len(snapshots)
        assert wait_for(lambda: len(snapshots) > n + 2)  # polling again
    finally:
        worker.stop()
        ctl.transport.close()
        unregister("poller")
