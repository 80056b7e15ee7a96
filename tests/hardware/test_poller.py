"""The polling worker: snapshots, disconnect, reconnect, power cycle."""

from __future__ import annotations

import threading
import time

from fibrobot_core.hardware.poller import ControllerWorker
from fibrobot_core.sim.mcs_simulator import Faults
from tests.hardware.conftest import simulated_unit


def wait_for(predicate, seconds=5.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def test_worker_polls_survives_a_disconnect_and_reports_a_power_cycle():
    with simulated_unit(0) as (_clock, sim, ctl):
        _poll_through_faults(sim, ctl)


def _poll_through_faults(sim, ctl):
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
