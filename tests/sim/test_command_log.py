"""The simulated controllers keep the newest commands only (bounded memory in sim-serve and in long
application sessions), while counting every one and letting a referee see each as it comes."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.sim.command_log import DEFAULT_ENTRIES, CommandLog
from fibrobot_core.sim.mcs_simulator import McsSimulator, SimChannel, default_unit


def test_the_log_counts_every_entry_keeps_the_newest_and_indexes_absolutely():
    log = CommandLog(maxlen=5)
    for k in range(12):
        log.append(k)
    assert len(log) == 12 and list(log) == [7, 8, 9, 10, 11] and log.first_kept == 7
    assert log[-1] == 11 and log[7] == 7 and log[10:] == [10, 11] and log[8:10] == [8, 9]
    with pytest.raises(IndexError, match="entry 3 was dropped: the log keeps the last 5"):
        log[3]
    with pytest.raises(IndexError, match="dropped"):
        log[2:]
    with pytest.raises(IndexError, match="out of range"):
        log[12]
    assert log[12:] == []


def test_a_simulator_left_running_holds_a_bounded_number_of_commands():
    sim = default_unit(0, VirtualClock())
    seen = []
    sim.on_command.append(seen.append)
    n = DEFAULT_ENTRIES + 2500
    for k in range(n):
        sim.handle(f":GP{k % 9}\n".encode())
    for log in (sim.log, sim.received, sim.received_at):
        assert len(log) == n and len(list(log)) == DEFAULT_ENTRIES
    assert len(seen) == n and seen[-1] == f":GP{(n - 1) % 9}\n".encode()  # every command passed the hook
    assert sim.log[-1] == (f":GP{(n - 1) % 9}\n".encode(), f":P{(n - 1) % 9},0\n".encode())


def test_what_the_tests_read_from_the_logs_still_works():
    sim = McsSimulator(channels=[SimChannel() for _ in range(3)], clock=VirtualClock(), log_entries=50)
    for _ in range(200):
        sim.handle(b":GP0\n")
    before = len(sim.received)
    sim.handle(b":MPA1,1000,0\n")
    sim.handle(b":GP1\n")
    assert sim.received[before:] == [b":MPA1,1000,0\n", b":GP1\n"]
    assert sim.received[-1] == b":GP1\n" and len(sim.received) == 202
    assert sum(c == b":GP0\n" for c, _ in sim.log) == 48  # of the 50 kept
