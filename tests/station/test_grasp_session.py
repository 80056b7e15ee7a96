"""A session that moves on (issue 20): failed targets are skipped for the rest of the sample, the
session stops at its goal, at its attempts or when nothing graspable is left, and pauses on a fault
or a stop that needs a person, resuming with its counts carried on.

Grasps fail honestly: the simulated rig's grasp judge is made strict (no fiber lies perpendicular
enough to the jaws), so the jaws close, the fiber does not come up and the verification sees it still
lying there; the planner is never consulted.  Every time is the simulated rig's clock."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import threading

import numpy as np
import pytest

from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.errors import BadInputError
from fibrobot_core.station.grasp_session import GraspSession, SessionGoal, needs_a_person
from fibrobot_core.station.skip_list import Place, SkipList
from fibrobot_core.station.station import Station

FEW = 1  # a sample with one graspable fiber among seven, as first seen
MANY = 3  # one with four


@pytest.fixture
def dry_rig(stereo_calibration, tmp_path):
    station = Station("dry-fiber", calibration=stereo_calibration, run=RunFolder(tmp_path / "runs", "dry-fiber"))
    yield station
    station.close()
    station.run.close()


@contextlib.contextmanager
def grasps_fail(station):
    """The simulated jaws hold no fiber: the judge asks a fiber to lie exactly perpendicular to them."""
    handling = station.bench.simulation.handling
    kept = handling.judge
    handling.judge = dataclasses.replace(kept, max_angle_deg=0.0)
    try:
        yield
    finally:
        handling.judge = kept


def _far_apart(a, b, um: float = 100.0) -> bool:
    return float(np.hypot(a[0] - b[0], a[1] - b[1])) > um


def _events(station) -> list[dict]:
    return [json.loads(line) for line in (station.run.folder / "events.jsonl").read_text().splitlines()]


def test_a_failed_target_is_skipped_with_its_cause_and_not_chosen_again(dry_rig):
    station = dry_rig
    station.new_sample(MANY)
    lists = []
    station.events.skips.connect(lists.append)
    with grasps_fail(station):
        first = GraspSession(station, SessionGoal(max_attempts=1)).run()
    assert first["state"] == "ended" and first["attempted"] == 1 and first["successes"] == 0
    (skipped,) = first["skipped"]
    assert "did not come up" in skipped["cause"] and first["attempts"][0]["skipped"]
    assert len(lists) == 1 and lists[0][0].cause == skipped["cause"]  # the list went out to the front ends
    assert any(e["event"] == "target skipped" and e["cause"] == skipped["cause"] for e in _events(station))

    logged = []
    station.events.log.connect(logged.append)
    second = GraspSession(station, SessionGoal(until_success=2, max_attempts=3)).run()
    said = [e for e in logged if e["event"] == "skipped" and e["reason"].startswith("failed earlier")]
    assert said and "(attempt 1): the fiber did not come up" in said[0]["reason"]
    assert second["attempted"] >= 1
    for attempt in second["attempts"]:  # never the skipped fiber again, wherever the stage turned it
        assert _far_apart(attempt["where_um"], skipped["where_um"]), (attempt, skipped)
    assert second["skipped"][0]["where_um"] == skipped["where_um"]  # still on the list: the same sample


def test_the_skip_list_is_cleared_by_the_operator_and_by_a_new_sample(dry_rig):
    station = dry_rig
    station.new_sample(FEW)
    with grasps_fail(station):
        GraspSession(station, SessionGoal(max_attempts=1)).run()
    assert len(station.skips) == 1
    lists, said = [], []
    station.events.skips.connect(lists.append)
    station.events.status.connect(said.append)
    assert station.clear_skips() == 1 and len(station.skips) == 0
    assert lists == [[]] and any("1 target may be chosen again" in s for s in said)
    assert station.clear_skips() == 0 and lists == [[]]  # nothing to clear: nothing said
    with grasps_fail(station):
        GraspSession(station, SessionGoal(max_attempts=1)).run()  # the same fiber, chosen again
    assert len(station.skips) == 1
    station.sample_changed()  # (the simulated rig: a new sample, generated)
    assert len(station.skips) == 0 and lists[-1] == []


def test_the_session_ends_when_its_successes_are_reached(dry_rig):
    station = dry_rig
    station.new_sample(MANY)
    states, progress, cycles = [], [], []
    station.events.session_state.connect(lambda state, why: states.append((state, why)))
    station.events.session_progress.connect(progress.append)
    t0 = station.bench.clock.now()
    report = GraspSession(station, SessionGoal(until_success=1), on_cycle=cycles.append).run()
    assert report["state"] == "ended" and report["goal_met"] and report["successes"] == 1
    assert report["reason"].startswith("goal met: 1 of")
    assert states[0] == ("running", "until 1 succeed, until nothing graspable is left")
    assert states[-1] == ("ended", report["reason"])
    assert progress[-1] == {"successes": 1, "attempts": report["attempted"], "until_success": 1, "max_attempts": None}
    assert [r.outcome for r in cycles][-1] == "success" and len(cycles) == report["cycles"]
    assert station.bench.clock.now() - t0 == pytest.approx(sum(r.cycle_s - r.compute_s - r.compile_s
                                                               for r in cycles), rel=0.05)  # the simulated clock


def test_the_session_ends_at_its_attempts(dry_rig):
    station = dry_rig
    station.new_sample(MANY)
    with grasps_fail(station):
        report = GraspSession(station, SessionGoal(until_success=5, max_attempts=2)).run()
    assert report["state"] == "ended" and not report["goal_met"]
    assert report["reason"] == "2 attempts made (at most 2), 0 succeeded"
    assert [a["outcome"] for a in report["attempts"]] == ["failure", "failure"]
    a, b = report["skipped"]  # two fibers, each tried once
    assert _far_apart(a["where_um"], b["where_um"])


def test_the_session_ends_when_nothing_graspable_is_left(dry_rig):
    station = dry_rig
    station.new_sample(FEW)
    with grasps_fail(station):
        report = GraspSession(station, SessionGoal()).run()  # no limits: until nothing is left
    n = report["attempted"]  # (the stage's turns show more of the sample's fibers as graspable)
    assert report["state"] == "ended" and n >= 1 and report["cycles"] == n + 1  # the last found nothing left
    assert {a["outcome"] for a in report["attempts"]} == {"failure"} and len(report["skipped"]) == n
    assert report["reason"].startswith(f"nothing graspable left: every remaining candidate is skipped ({n} on")
    with pytest.raises(BadInputError, match="has ended"):
        GraspSession.run(_ended(station))


def _ended(station):
    session = GraspSession(station)
    session.state, session.reason = "ended", "done"
    return session


def test_a_stop_during_a_cycle_pauses_the_session_and_it_resumes_with_its_counts(dry_rig):
    station = dry_rig
    station.new_sample(MANY)

    def stop_on_descend(name, index, total):
        if name == "descend":
            station.events.step.disconnect(stop_on_descend)
            threading.Timer(0.0, station.stop_all, args=("STOP ALL pressed (test)",)).start()
    station.events.step.connect(stop_on_descend)
    session = GraspSession(station, SessionGoal(until_success=1, max_attempts=4))
    report = session.run()
    assert report["state"] == "paused" and report["paused_for"] == "stopped"
    assert report["attempts"][0]["outcome"] == "aborted" and not report["attempts"][0]["skipped"]
    assert report["attempted"] == 0  # (listed, but no attempt on its target: it came to no verdict)
    assert len(station.skips) == 0  # a stopped target is no failed one
    again = session.run()  # still stopped: paused again, nothing attempted
    assert again["state"] == "paused" and "press Resume" in again["reason"] and again["cycles"] == 1
    station.resume()
    done = session.run()
    assert done["state"] == "ended" and done["goal_met"] and done["successes"] == 1
    assert done["cycles"] >= 2 and done["attempts"][0]["outcome"] == "aborted"  # the counts carried on


def test_a_lost_controller_pauses_the_session_and_it_resumes_after_recovery(dry_rig):
    station = dry_rig
    station.new_sample(MANY)
    unit = station.bench.simulation.devices.units["mcs0"]
    unit.faults.disconnect_after = unit._count + 40  # the line dies mid-cycle
    session = GraspSession(station, SessionGoal(until_success=1))
    report = session.run()
    assert report["state"] == "paused" and report["paused_for"] == "fault"
    assert report["attempts"][0]["outcome"] == "fault" and "resume the session" in report["reason"]
    assert len(station.skips) == 0
    unit.faults.disconnect_after = None  # the cable plugged back in
    done = session.run()  # the next cycle recovers first (reconnects), then goes on
    assert done["state"] == "ended" and done["goal_met"] and done["cycles"] >= 2


def test_a_pause_asked_between_cycles_holds_the_next_one(dry_rig):
    station = dry_rig
    station.new_sample(MANY)
    session = GraspSession(station, SessionGoal(until_success=3),
                           on_cycle=lambda result: session.request_pause("Abort pressed"))
    report = session.run()
    assert report["state"] == "paused" and report["paused_for"] == "operator" and report["cycles"] == 1
    assert report["reason"].startswith("Abort pressed")


def test_goals_and_what_needs_a_person():
    assert SessionGoal.of(0, 0) == SessionGoal() and SessionGoal.of(2, 0) == SessionGoal(2, None)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(BadInputError):
            SessionGoal(until_success=bad)
    assert SessionGoal(1, 3).describe() == "until 1 succeed, at most 3 attempts, until nothing graspable is left"
    result = type("R", (), {"safe_state": None, "outcome": "failure", "cause": "x"})()
    assert needs_a_person(result) is None
    result.outcome = "fault"
    assert "a fault needs a person" in needs_a_person(result)
    result.outcome, result.safe_state = "failure", ["N: no reply"]
    assert "safe state was not reached" in needs_a_person(result)


def test_a_place_is_the_same_target_within_the_tolerance_and_of_the_same_kind():
    a = Place("fiber", (0.0, 0.0), 1000.0, 0.0, True)
    skips = SkipList()
    skips.add(a, "the fiber did not come up")
    assert skips.find(Place("fiber", (60.0, 60.0), 1100.0, 12.0, True)) is not None  # carried by the axis
    assert skips.find(Place("fiber", (90.0, 90.0), 1000.0, 0.0, True)) is None  # 127 µm away
    assert skips.find(Place("fiber", (0.0, 0.0), 500.0, 0.0, True)) is None  # a crossing fiber, shorter
    assert skips.find(Place("bond", (0.0, 0.0), 1000.0, 0.0, True)) is None
    skips.add(Place("fiber", (10.0, 10.0), 1000.0, 0.0, True), "nothing in the jaws")
    assert len(skips) == 1 and skips.entries[0].cause == "nothing in the jaws"  # one entry, the newest cause
    unplaced = SkipList()  # no calibrated axis: a place holds only at the stage angle it was seen at
    unplaced.add(Place("fiber", (0.0, 0.0), 1000.0, 5.0, False), "the fiber did not come up")
    assert unplaced.find(Place("fiber", (0.0, 0.0), 1000.0, 5.0, False)) is not None
    assert unplaced.find(Place("fiber", (0.0, 0.0), 1000.0, 8.0, False)) is None
