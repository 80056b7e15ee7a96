"""A positioner blocked by something in its way (a fiber between the jaws, the glass under a tip)
stays in contact and keeps driving: status 4 for as long as the target is beyond the contact, the
read-out at the contact -- the behaviour a driver's blocked-jaw and touch-down detection meet."""

from __future__ import annotations

from fibrobot_core.clock import VirtualClock
from fibrobot_core.sim.mcs_simulator import McsSimulator, SimChannel


def _ask(sim, line: str) -> str:
    return sim.handle(f":{line}\n".encode()).decode().strip()


def _closing_on(contact_nm: float):
    def obstacle(frm: float, to: float):
        return contact_nm if frm >= contact_nm > to else None  # in the way of a motion downwards
    return obstacle


def test_a_blocked_positioner_stays_at_the_contact_and_keeps_driving():
    sim = McsSimulator(channels=[SimChannel(phys=500_000.0)], clock=VirtualClock())
    sim.channels[0].obstacle = _closing_on(120_000.0)
    assert _ask(sim, "MPA0,0,0") == ":E0,0"
    sim.clock.sleep(5.0)
    assert _ask(sim, "GP0") == ":P0,120000"
    assert _ask(sim, "GS0") == ":S0,4"  # still driving against it
    assert sim.channels[0].blocked
    assert _ask(sim, "MPA0,300000,0") == ":E0,0"  # backing off is free
    sim.clock.sleep(5.0)
    assert _ask(sim, "GP0") == ":P0,300000" and _ask(sim, "GS0") == ":S0,0"
    assert not sim.channels[0].blocked


def test_a_target_short_of_the_obstacle_is_reached():
    sim = McsSimulator(channels=[SimChannel(phys=500_000.0)], clock=VirtualClock())
    sim.channels[0].obstacle = _closing_on(120_000.0)
    assert _ask(sim, "MPA0,200000,0") == ":E0,0"
    sim.clock.sleep(5.0)
    assert _ask(sim, "GP0") == ":P0,200000" and _ask(sim, "GS0") == ":S0,0"


def test_a_stop_ends_the_push():
    sim = McsSimulator(channels=[SimChannel(phys=500_000.0)], clock=VirtualClock())
    sim.channels[0].obstacle = _closing_on(120_000.0)
    _ask(sim, "MPA0,0,0")
    sim.clock.sleep(5.0)
    assert _ask(sim, "S0") == ":E0,0" and _ask(sim, "GS0") == ":S0,0" and _ask(sim, "GP0") == ":P0,120000"


def test_re_targeted_at_the_contact_it_arrives_and_holds():
    """What a gripper does once its jaw is blocked: a new target at the reached position ends the push."""
    sim = McsSimulator(channels=[SimChannel(phys=500_000.0)], clock=VirtualClock())
    sim.channels[0].obstacle = _closing_on(120_000.0)
    _ask(sim, "MPA0,0,0")
    sim.clock.sleep(5.0)
    assert _ask(sim, "MPA0,120000,1000") == ":E0,0"
    sim.clock.sleep(0.1)
    assert _ask(sim, "GS0") == ":S0,3" and _ask(sim, "GP0") == ":P0,120000"  # holding, not driving
