"""Supervised mode: accept, reject (next target), override in 2D or 3D with rule warnings, forced points."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from fibrobot_core.automation.override import OverrideRefused, OverrideSession, QueueSupervisor
from fibrobot_core.automation.sequence import Decision


def test_reject_moves_on_to_the_next_target(wet_rig):
    auto = wet_rig
    seen = []

    def supervisor(proposal):
        seen.append(proposal.candidate.entry["id"])
        return Decision("reject") if len(seen) == 1 else Decision("accept")
    auto.supervisor = supervisor
    auto.new_sample(310)
    result = auto.cycle(310)
    assert len(seen) == 2 and seen[0] != seen[1]
    assert result.outcome == "success" and result.target["id"] == seen[1]


def test_a_pixel_in_either_view_snaps_to_the_skeleton_and_the_rules_are_checked(dry_rig):
    auto = dry_rig
    captured = {}

    def supervisor(proposal):
        session = OverrideSession(proposal, auto.frames)
        c = proposal.candidate
        # a pixel 3 px beside the fiber, in view 2, halfway between the proposed points
        from fibrobot_core.automation.targets import project_to_view

        uv = project_to_view(auto.frames, "N", c.centerline_um, 1)
        k = len(uv) // 2
        near = uv[k] + [3.0, 0.0]
        warnings = session.move("N", view=1, uv_px=near)
        snapped = session.points["N"]
        captured["off_curve_um"] = float(np.min(np.linalg.norm(c.centerline_um - snapped, axis=1)))
        captured["warnings_2d"] = warnings
        # a 3D point far from the fiber: warned, refused unless forced
        session.move("S", point_um=proposal.points_um["S"] + np.array([0.0, 0.0, 0.0]))
        far = session.move("S", point_um=proposal.points_um["S"] + np.array([200.0, 0.0, 0.0]))
        captured["warnings_3d"] = far
        with pytest.raises(OverrideRefused, match="off the fiber"):
            session.decision()
        session.reset()
        session.move("N", point_um=proposal.points_um["N"] + np.array([0.0, 0.0, 5.0]))
        decision = session.decision()
        captured["overrides"] = decision.overrides
        return decision
    auto.supervisor = supervisor
    auto.new_sample(301)
    result = auto.cycle(301)
    assert captured["off_curve_um"] < 1e-6  # on the centerline
    assert any("off the fiber" in w for w in captured["warnings_3d"])
    (o,) = captured["overrides"]
    assert o["gripper"] == "N" and o["displacement_um"] == pytest.approx(5.0, abs=1e-6) and not o["forced"]
    assert result.overrides == captured["overrides"] and result.outcome == "success"


def test_a_forced_point_is_marked_and_recorded(wet_rig, tmp_path):
    from fibrobot_core.automation.record import MeasurementRecord

    auto = wet_rig

    def supervisor(proposal):
        session = OverrideSession(proposal, auto.frames)
        session.move("N", point_um=proposal.points_um["N"] + np.array([0.0, 150.0, 0.0]))
        return session.decision(force=True)
    auto.supervisor = supervisor
    auto.new_sample(311)
    result = auto.cycle(311)
    (o,) = result.overrides
    assert o["forced"] and o["displacement_um"] == pytest.approx(150.0, abs=1e-6) and o["warnings"]
    record = MeasurementRecord(tmp_path / "r.sqlite")
    run = record.start_run(mode="wet")
    handled = record.add(run, 1, result)
    row = record.db.execute("SELECT gripper, displacement_um, forced FROM overrides WHERE handled_id = ?",
                            (handled,)).fetchone()
    assert row == ("N", pytest.approx(150.0, abs=1e-3), 1)
    record.close()


def test_the_queue_supervisor_waits_for_another_thread_and_abort_still_works(wet_rig):
    auto = wet_rig
    sup = QueueSupervisor(auto.control)
    auto.supervisor = sup

    def answer():
        while sup.pending is None:
            threading.Event().wait(0.01)
        sup.submit(Decision("accept"))
    t = threading.Thread(target=answer)
    t.start()
    auto.new_sample(312)
    assert auto.cycle(312).outcome == "success"
    t.join()
    # nobody answers: abort gets the sequence out (sent once the proposal waits: a cycle begins by
    # clearing an abort left from before it)
    def abort_while_waiting():
        while sup.pending is None:
            threading.Event().wait(0.01)
        threading.Event().wait(0.3)
        auto.control.abort()
    threading.Thread(target=abort_while_waiting, daemon=True).start()
    auto.new_sample(313)
    result = auto.cycle(313)
    assert result.outcome == "aborted"


def test_a_bond_runs_supervised_with_w_moved_along_its_fiber(bond_rig):
    """W's point dragged (in view 1) 80 µm further out along the secondary fiber: checked, accepted,
    grasped and pulled apart; the override carries through the stage turn onto the secondary."""
    from fibrobot_core.automation.targets import project_to_view
    from fibrobot_core.stereo.curves import arc_length

    auto = bond_rig
    moved = {}

    def supervisor(proposal):
        session = OverrideSession(proposal, auto.frames)
        sec = proposal.candidate.secondary_um
        k = int(np.argmin(np.linalg.norm(sec - proposal.points_um["W"], axis=1)))
        s = arc_length(sec[:, :2])
        outward = 1 if s[k] > s[-1] / 2 else -1  # towards W's end of the secondary
        j = int(np.argmin(np.abs(s - (s[k] + outward * 80.0))))
        uv = project_to_view(auto.frames, "N", sec[j], 0)[0]
        warnings = session.move("W", view=0, uv_px=uv)
        moved["warnings"] = warnings
        decision = session.decision()
        moved["d"] = decision.overrides[0]["displacement_um"]
        return decision
    auto.supervisor = supervisor
    auto.new_sample(105)
    result = auto.cycle(105)
    assert moved["warnings"] == [] and 60.0 < moved["d"] < 100.0
    assert result.outcome == "success", result.cause
    assert result.overrides and result.overrides[0]["gripper"] == "W"


def _proposal_of(station, seed: int):
    """The proposal a supervised cycle would make on sample ``seed`` (detected, nothing moved)."""
    from fibrobot_core.automation.cycle_geometry import grippers_for_turn
    from fibrobot_core.automation.sequence import Proposal

    station.new_sample(seed)
    detection = station.detect()
    c = detection.candidates[0]
    kind = "bond" if c.kind == "bond" else "fiber"
    return Proposal(station.mode, c, grippers_for_turn(station.frames, station.params, kind, c, c.points_um), {})


def test_s_dragged_north_of_n_breaks_the_grippers_order_and_cannot_be_forced(dry_rig):
    """N and S swapped on the fiber: every distance and ending still passes, but after the stage's turn
    N's point would lie south of S's (the grippers would cross): a named rule fails, even forced."""
    proposal = _proposal_of(dry_rig, 301)
    session = OverrideSession(proposal, dry_rig.frames)
    assert session.warnings() == []  # as proposed
    n, s = proposal.points_um["N"], proposal.points_um["S"]
    session.move("S", point_um=n)
    warnings = session.move("N", point_um=s)
    order = [w for w in warnings if w.startswith("order:")]
    assert order and "N" in order[0] and "south of S" in order[0], warnings
    assert not [w for w in warnings if not w.startswith("order:")]  # the other rules pass: only the order
    with pytest.raises(OverrideRefused, match="order:"):
        session.decision()
    with pytest.raises(OverrideRefused, match="cannot be forced"):
        session.decision(force=True)
    session.reset()
    assert session.warnings() == []


def test_a_bonds_primary_points_must_lie_either_side_of_the_bond(bond_rig):
    """S dragged along the primary onto N's side of the bond: after the turn the bond is no longer
    between N and S (W pulls the secondary away from between them): a named order rule fails."""
    from fibrobot_core.stereo.curves import arc_length

    proposal = _proposal_of(bond_rig, 105)
    c = proposal.candidate
    assert c.kind == "bond"
    session = OverrideSession(proposal, bond_rig.frames)
    assert session.warnings() == []
    line = c.centerline_um
    s = arc_length(line[:, :2])
    k_bond = int(np.argmin(np.linalg.norm(line - c.bond_point_um, axis=1)))
    k_n = int(np.argmin(np.linalg.norm(line - proposal.points_um["N"], axis=1)))
    step = 1 if k_n > k_bond else -1  # from the bond towards N's end
    j = int(np.argmin(np.abs(s - (s[k_bond] + step * 40.0))))  # just past the bond, on N's side
    warnings = session.move("S", point_um=line[j])
    assert any(w.startswith("order:") and "bond" in w for w in warnings), warnings
    with pytest.raises(OverrideRefused, match="cannot be forced"):
        session.decision(force=True)
