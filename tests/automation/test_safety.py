"""Motion safety: plans are checked before anything moves; abort and faults end in the safe state."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from fibrobot_core.automation.motion import Phase, PlanRefused, run_phase


def _positions(auto):
    return {k: round(v, 3) for k, v in auto.bench.rig.positions().items()}


def test_a_target_outside_the_soft_limits_is_refused_before_anything_moves(wet_rig):
    auto = wet_rig
    before = _positions(auto)
    here = auto.checker.current_positions()
    with pytest.raises(PlanRefused, match="soft limits"):
        run_phase(auto.bench.rig, auto.checker, Phase("out", {"N": here["N"] + [0.0, 0.0, 25000.0]}, 1000.0))
    assert _positions(auto) == before


def test_no_path_goes_below_the_glass(wet_rig):
    auto = wet_rig
    f = auto.frames["N"]
    here = auto.checker.current_positions()["N"]
    below = here.copy()
    below[2] = f.glass_z_um - f.marker_to_tip_um[2] - 20.0  # the tip 20 µm into the glass
    before = _positions(auto)
    with pytest.raises(PlanRefused, match="below the glass"):
        run_phase(auto.bench.rig, auto.checker, Phase("down", {"N": below}, 1000.0))
    assert _positions(auto) == before


def test_a_path_through_a_keep_out_zone_is_refused(wet_rig):
    from fibrobot_core.hardware.profile import KeepOut

    auto = wet_rig
    m = auto.bench.rig.manipulators["N"]
    here = np.array(m.position_um())
    # a box between here and a point 2 mm along x: both ends are outside it, the path is not
    box = KeepOut("N", (here[0] + 800, here[1] - 100, here[2] - 100), (here[0] + 1200, here[1] + 100, here[2] + 100))
    m.keep_out = (*m.keep_out, box)
    try:
        with pytest.raises(PlanRefused, match="keep-out"):
            run_phase(auto.bench.rig, auto.checker, Phase("across", {"N": here + [2000.0, 0.0, 0.0]}, 1000.0))
    finally:
        m.keep_out = m.keep_out[:-1]


def test_grippers_that_would_meet_are_refused(dry_rig):
    """N driven to where S's jaw is: the bodies would meet."""
    auto = dry_rig
    fr = auto.frames
    s_tip = fr["S"].tip_um(auto.bench.rig.manipulators["S"].position_um())
    n_target = fr.command_for_tip("N", fr.transfer(s_tip, "S", "N")[0])
    before = _positions(auto)
    with pytest.raises(PlanRefused, match="grippers N and S would come within"):
        run_phase(auto.bench.rig, auto.checker, Phase("crash", {"N": n_target}, 1000.0))
    assert _positions(auto) == before


def test_abort_during_the_approach_ends_in_the_safe_state(dry_rig):
    """Abort pressed while the grippers descend: the axes stop, every tip rises
    to the safe height, the jaws open, and the cycle says it was aborted."""
    auto = dry_rig
    auto.new_sample(301)

    def abort_on_descend(name, index, total):
        if name == "descend":
            threading.Timer(0.0, auto.control.abort, args=("abort pressed (test)",)).start()
    auto.events.step.connect(abort_on_descend)
    try:
        result = auto.cycle(301)
    finally:
        auto.events.step.disconnect(abort_on_descend)
    assert result.outcome == "aborted" and "abort pressed" in result.cause
    assert result.safe_state == []  # nothing stood in the way of the safe state
    for g in ("N", "S"):
        f = auto.frames[g]
        tip_z = auto.bench.rig.manipulators[g].position_um()[2] + f.marker_to_tip_um[2] - f.glass_z_um
        assert tip_z >= auto.params.safe_height_um - 1.0
        assert not auto.bench.rig.controllers["mcs0"].poll([0, 1, 2])[0].moving
    # the next cycle recovers and works
    auto.new_sample(303)
    assert auto.cycle(303).outcome == "success"


def test_a_lost_controller_mid_cycle_is_a_named_fault_and_the_next_cycle_recovers(wet_rig):
    auto = wet_rig
    sim = auto.bench.simulation.devices.units["mcs0"]
    auto.new_sample(304)
    sim.faults.disconnect_after = sim._count + 40  # dies during the approach
    result = auto.cycle(304)
    assert result.outcome == "fault"
    assert "disconnect" in result.cause.lower() or "lost" in result.cause.lower()
    assert result.safe_state  # what could not be done is said (the line is dead)
    sim.faults.disconnect_after = None  # the cable is plugged back in
    auto.new_sample(305)
    again = auto.cycle(305)
    assert again.outcome == "success", again.cause


def test_pause_holds_the_sequence_and_resume_goes_on(wet_rig):
    auto = wet_rig
    auto.new_sample(306)
    seen = []

    def pause_once(name, index, total):
        if name == "approach" and not seen:
            seen.append(name)
            auto.control.pause()
            threading.Timer(0.3, auto.control.resume).start()
    auto.events.step.connect(pause_once)
    try:
        result = auto.cycle(306)
    finally:
        auto.events.step.disconnect(pause_once)
    assert seen and result.outcome == "success"
