"""The one stop and the one fault handler (issues "operator trust" and "nothing unsafe passes silently").

A stop is tripped from another thread at a chosen command on the wire (the simulator's referee hook),
as the GUI's STOP ALL and the CLI's Ctrl-C do; what the rig is sent afterwards is read off the wire.
"""

from __future__ import annotations

import re
import threading
import time

import pytest

from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.calibration.run import CalibrationCancelled
from fibrobot_core.errors import FibrobotError
from fibrobot_core.hardware.axes import LinearAxis, MoveStopped, SoftLimits
from fibrobot_core.station import calibrating
from fibrobot_core.station.station import CycleRefused, Station
from fibrobot_core.station.stop import StopLatch, Stopped
from fibrobot_core.station.trials import run_trials
from tests.hardware.conftest import simulated_unit

MOVE = re.compile(rb"^:(MPA|MAA)(\d+),")


@pytest.fixture
def dry_rig(stereo_calibration, tmp_path):
    """Fibrobot II in the dry-fiber mode with a run folder (every attempt recorded)."""
    station = Station("dry-fiber", calibration=stereo_calibration, run=RunFolder(tmp_path / "runs", "dry-fiber"))
    yield station
    station.close()
    station.run.close()


def _units(station):
    return station.bench.simulation.devices.units


def _moves_after(station, marks):
    """The absolute moves each unit received after ``marks`` (unit -> count of lines then)."""
    out = []
    for name, unit in _units(station).items():
        for line in unit.received[marks[name]:]:
            if MOVE.match(line):
                out.append((name, line.strip().decode()))
    return out


def _marks(station):
    return {name: len(unit.received) for name, unit in _units(station).items()}


def _axis_of(station, unit_name: str, line: str) -> str:
    channel = int(MOVE.match(line.encode()).group(2))
    for spec in station.profile.axes:
        if spec.controller == unit_name and spec.channel == channel:
            return spec.name
    raise AssertionError(f"no axis on {unit_name} channel {channel}")


def _stop_at_move(station, n: int, reason: str = "STOP ALL pressed"):
    """Trip the station's stop from another thread when the ``n``-th absolute move from now is on the
    wire (as the GUI's button does); returns {unit: lines received when the stop was tripped}."""
    seen, at = [0], {}
    lock = threading.Lock()

    def hook(line):
        if not MOVE.match(line.strip()):
            return
        with lock:
            seen[0] += 1
            if seen[0] != n:
                return
        at.update({name: len(unit.received) for name, unit in _units(station).items()})
        threading.Thread(target=station.stop_all, args=(reason,)).start()
        deadline = time.monotonic() + 2.0
        while not station.control.aborted and time.monotonic() < deadline:  # the trip's first act
            time.sleep(0.001)

    for unit in _units(station).values():
        unit.on_command.append(hook)
    return at


def _after_stop_only_safe_state(station, at):
    """What was sent after the stop: only the safe state's straight raises and the jaws' opening."""
    for unit_name, line in _moves_after(station, at):
        axis = _axis_of(station, unit_name, line)
        assert axis.endswith(".z") or axis.startswith("gripper."), f"{axis} moved after the stop: {line}"


def test_a_stop_during_the_ready_approach_before_a_cycle_ends_it_in_the_safe_state(dry_rig):
    station = dry_rig
    said = []
    station.events.status.connect(said.append)
    station._at_ready = False  # (as after a mode switch or a reconnect: the grippers go to ready first)
    at = _stop_at_move(station, 2)
    result = station.cycle(3)
    assert result.outcome == "aborted"
    assert result.cause.startswith("prepare: ") and "STOP ALL pressed" in result.cause
    _after_stop_only_safe_state(station, at)
    assert station.stopped
    marks = _marks(station)
    with pytest.raises(CycleRefused, match="resume first"):
        station.cycle(4)
    assert _moves_after(station, marks) == []  # the stop is not cleared by what it stopped
    station.resume()
    said.clear()
    again = station.cycle(4)  # recovers first (the last one was stopped), then runs
    assert again.outcome in ("success", "failure", "nothing")
    assert said[0].startswith("recovering first") and any(s.startswith("safe state:") for s in said)


def test_a_stop_mid_cycle_logs_every_motion_of_the_safe_state(dry_rig):
    station = dry_rig
    logged = []
    station.events.log.connect(logged.append)
    at = _stop_at_move(station, 6)
    result = station.cycle(5)
    assert result.outcome == "aborted"
    _after_stop_only_safe_state(station, at)
    actions = [d["action"] for d in logged if d.get("event") == "safe_state"]
    assert actions[0].startswith("safe state: every axis stopped")
    raised = [a for a in actions if " raised from z = " in a]
    z_moves = [line for unit, line in _moves_after(station, at) if _axis_of(station, unit, line).endswith(".z")]
    assert len(raised) == len(z_moves)  # each motion of the safe state said, none unsaid


def test_a_stopped_move_is_not_a_finished_one():
    with simulated_unit(0) as (clock, _sim, ctl):
        axis = LinearAxis("N.x", ctl, 0, SoftLimits(-5000, 5000), clock=clock)
        axis.set_speed(100.0)
        status = axis.move_to_um(2000)
        clock.sleep(1.0)
        ctl.stop_all()  # (another thread's STOP ALL)
        with pytest.raises(MoveStopped, match="was stopped at"):
            status.wait()
        arrived = axis.move_to_um(axis.position_um() + 1.0)
        arrived.wait()
        ctl.stop_all()  # a stop after the move had ended does not undo it
        assert arrived.wait() == pytest.approx(arrived.target, abs=0.01)


def test_a_refused_cycle_moves_nothing(dry_rig):
    station = dry_rig
    station.set_imaging({"zoom": 3.0})
    marks = _marks(station)
    with pytest.raises(CycleRefused, match="zoom"):
        station.cycle(1)
    assert _moves_after(station, marks) == []
    station.set_imaging({"zoom": 2.0})
    station.stop_all()
    marks = _marks(station)
    for attempt in (station.cycle, lambda: station.jog("N.x", 10.0), station.recover,
                    lambda: station.set_imaging({"zoom": 3.0}), lambda: station.gripper("N", False)):
        with pytest.raises((CycleRefused, Stopped)):
            attempt()
    assert _moves_after(station, marks) == []


def test_a_stop_before_the_rig_is_open_stops_the_opening(stereo_calibration):
    latch = StopLatch()
    assert latch.trip() == ["the rig is not open yet: it is stopped as soon as it is"]
    with pytest.raises(Stopped):
        Station("dry-fiber", calibration=stereo_calibration, latch=latch)


def test_a_stop_ends_a_calibration_run_and_the_lights_are_as_before(dry_rig):
    station = dry_rig
    rig = station.rig
    before = (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent)
    at = _stop_at_move(station, 4)
    with pytest.raises((CalibrationCancelled, Stopped)):
        calibrating.calibrate(station, "W")
    assert _moves_after(station, at) == []
    assert (rig.backlight.intensity_percent, rig.calibration_light.intensity_percent) == before


def test_the_fault_soak_ends_every_fault_in_the_safe_state_and_most_cycles_succeed(dry_rig):
    """The issue's rates: 5% dropped and 5% garbled replies, 2% error replies, the line lost every
    500 commands of a unit; on the virtual clock."""
    station = dry_rig
    station.inject_faults("drop=0.05,garble=0.05,error=0.02,disconnect_every=500,seed=7")
    report = run_trials(station, 8, seed=40)  # no exception escapes
    cycles = report["cycles"]
    assert len(cycles) == 8
    assert report["successes"] >= 0.8 * len(cycles)
    incidents = station.incidents()
    assert incidents["retried"] > 50 and incidents["reconnected"] >= 1  # the faults happened
    assert incidents["moves outside the soft limits"] == 0 and incidents["absolute moves sent"] > 100
    assert len(station.run.record.rows()) == len(cycles)  # every attempt recorded
    for c in cycles:
        if c["outcome"] == "fault":
            assert c["cause"] and ":" in c["cause"]


def test_faults_outside_a_cycle_end_in_the_safe_state_and_are_recorded(dry_rig):
    station = dry_rig
    said = []
    station.events.status.connect(said.append)
    rotary = station.rig.rotary
    rotary.move_to_deg(-10.0).wait()
    station.inject_faults("error=0.99")  # the stage's reset for the next sample fails
    report = run_trials(station, 2, seed=50)
    assert [c["outcome"] for c in report["cycles"]] == ["fault", "fault"]
    assert all(c["cause"].startswith("new sample: ") for c in report["cycles"])
    assert [r["outcome"] for r in station.run.record.rows()] == ["fault", "fault"]
    assert any(s.startswith("safe state: every axis stopped") for s in said)


def test_bad_fault_specs_are_refused_naming_the_item(dry_rig):
    for spec, words in (("drop=2", "rate"), ("dorp=0.1", "known"), ("disconnect_every=x", "number"),
                        ("drop", "KEY=VALUE")):
        with pytest.raises(FibrobotError, match=words):
            dry_rig.inject_faults(spec)
