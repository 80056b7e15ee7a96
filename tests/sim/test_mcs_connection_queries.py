"""The simulated MCS answers what public MCS ASCII clients send when they connect (issue 16: GCM, GSD,
GCT beside SCM, GNC, GST, GIV, GSI, GCLS) and keeps the controller's keep-alive watchdog (``K``): a host
that goes silent for longer than it set has every positioner stopped where it is."""

from __future__ import annotations

import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.sim.mcs_simulator import McsSimulator, SimChannel


def _sim():
    return McsSimulator(channels=[SimChannel() for _ in range(3)], clock=VirtualClock())


def _ask(sim, line: str) -> str:
    return sim.handle(f":{line}\n".encode()).decode().strip()


def test_the_queries_a_connecting_client_sends_are_answered():
    sim = _sim()
    answers = {q: _ask(sim, q) for q in ("SCM0", "GNC", "GIV", "GSI", "GCM", "GST0", "GSD1", "GCT2", "GCLS0")}
    assert not any(a.startswith(":E") and not a.endswith(",0") for a in answers.values()), answers
    assert answers["GCM"] == ":CM0"  # synchronous, the only mode SCM accepts
    assert answers["GSD1"] == ":SD1,0" and answers["GCT2"] == ":CT2,0"  # forward; a positioner
    assert _ask(sim, "SSD1,1") == ":E1,0" and _ask(sim, "GSD1") == ":SD1,1"
    assert _ask(sim, "SSD1,2") == ":E1,7"  # a direction is 0 or 1
    assert _ask(sim, "GCT3") == ":E3,154"  # no such channel


def _moving(sim):
    assert _ask(sim, "MPA0,4000000,0") == ":E0,0"  # 4 mm at full speed (2 mm/s): 2 s
    return sim.clock


def test_the_keep_alive_stops_every_positioner_when_the_host_goes_silent():
    sim = _sim()
    assert _ask(sim, "K500") == ":E-1,0"
    clock = _moving(sim)
    clock.sleep(1.5)  # nothing sent for 1.5 s: the watchdog fired at 0.5 s
    assert _ask(sim, "GS0") == ":S0,0"
    assert int(_ask(sim, "GP0").split(",")[1]) == pytest.approx(1_000_000, abs=1000)  # stopped at 1 mm
    assert sim.keep_alive_trips == 1


def test_a_host_that_keeps_talking_is_not_stopped_and_k0_switches_the_watchdog_off():
    sim = _sim()
    _ask(sim, "K500")
    clock = _moving(sim)
    for _ in range(8):  # polled every 0.3 s, as a driver does during a move
        clock.sleep(0.3)
        _ask(sim, "GS0")
    assert _ask(sim, "GP0") == ":P0,4000000" and sim.keep_alive_trips == 0
    _ask(sim, "K0")
    _ask(sim, "MPA0,0,0")
    clock.sleep(5.0)
    assert _ask(sim, "GP0") == ":P0,0" and sim.keep_alive_trips == 0
    assert _ask(sim, "K-1") == ":E-1,7"
