"""A session on the sample on the stage: cycles until its goal, failed targets skipped (no Qt).

The session runs :meth:`Station.cycle` again and again on what lies on the
stage (the simulated rig's and a real rig's alike: the same code), each cycle
choosing among the graspable targets that are not on the station's skip list
(:mod:`fibrobot_core.station.skip_list`).  After each cycle:

- success: counted; the target has left the sample (a lifted fiber goes
  with the grippers, a broken bond is no bond any more);
- failure (nothing in the jaws, the fiber did not come up, the bond did not
  break, the target lost after the turn, a plan refused for it): the target
  goes on the skip list with its cause, and the next cycle chooses another;
- a fault that needs a person pauses the session, said with what to do:
  a stop (STOP ALL, Ctrl-C) or Abort, a lost connection or another device
  fault, a limit met while moving, the safe state not reached, a gripper that
  did not release, a cycle the station refuses (not referenced, zoom), a
  failure that names no target (it would recur at every cycle).

It ends when ``until_success`` cycles have succeeded, ``max_attempts``
cycles have been attempted (a cycle that found nothing to grasp is no
attempt, nor one stopped or faulted before its verdict), or nothing
graspable is left (every remaining candidate skipped, or none found). A
paused session resumes with :meth:`GraspSession.run` (after Resume, if it
was a stop); its counts carry on. :meth:`request_pause` (any thread: the
GUI's Abort between two cycles) pauses it before its next cycle. Progress
goes out as the station's ``session_*`` events.

The skip list is the station's (``station.skips``): it outlives a session and
holds until the sample changes (:meth:`Station.new_sample`,
:meth:`Station.sample_changed`), other calibrations are used, or the
operator clears it (:meth:`Station.clear_skips`).
"""

from __future__ import annotations

from dataclasses import dataclass

from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.station.skip_list import place_of

#: a gripper whose jaws read under this share of the commanded opening after a cycle did not release
RELEASED_SHARE = 0.5
SCHEMA_VERSION = 1
#: why a session paused (``GraspSession.paused_for``)
PAUSE_KINDS = ("stopped", "fault", "refused", "operator")


@dataclass(frozen=True)
class SessionGoal:
    """When a session ends (None: no such limit; with neither it runs until nothing graspable is left)."""

    until_success: int | None = None
    max_attempts: int | None = None

    def __post_init__(self):
        for name in ("until_success", "max_attempts"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < 1):
                raise BadInputError(f"the session's {name.replace('_', ' ')} must be a whole number of at "
                                    f"least 1 (or none); got {value!r}")

    @classmethod
    def of(cls, until_success: int | None, max_attempts: int | None) -> SessionGoal:
        """From the front ends' numbers, 0 or None meaning no such limit."""
        return cls(until_success or None, max_attempts or None)

    def describe(self) -> str:
        parts = ([f"until {self.until_success} succeed"] if self.until_success else []) + \
            ([f"at most {self.max_attempts} attempts"] if self.max_attempts else [])
        return ", ".join(parts + ["until nothing graspable is left"])


@dataclass
class Attempt:
    number: int  # 1, 2, ... in this session
    outcome: str  # the cycle's
    cause: str | None
    target_id: object
    where_um: list | None  # the target's place in the sample's frame (None: no target was chosen)
    cycle_s: float
    skipped: bool  # the target went on the skip list

    def to_dict(self) -> dict:
        return {"attempt": self.number, "outcome": self.outcome, "cause": self.cause, "target_id": self.target_id,
                "where_um": self.where_um, "cycle_s": round(self.cycle_s, 3), "skipped": self.skipped}


class GraspSession:
    """Cycles on ``station``'s sample towards ``goal``; :meth:`run` until it ends or pauses."""

    def __init__(self, station, goal: SessionGoal | None = None, *, supervised: bool = False, on_cycle=None):
        """``on_cycle(result)``: after each cycle, once the run folder and the record have it."""
        self.station, self.goal = station, goal or SessionGoal()
        self.mode = station.mode  # (its targets are this mode's: after a mode switch, a new session)
        self.supervised = supervised
        self.on_cycle = on_cycle or (lambda result: None)
        self.attempts: list[Attempt] = []
        self.successes = 0
        self.cycles = 0  # every cycle run, "nothing" included
        self.state = "ready"  # "running", "paused" (resumable), "ended"
        self.reason: str | None = None  # why it paused or ended
        self.paused_for: str | None = None  # one of PAUSE_KINDS while paused
        self.goal_met = False  # ended with until_success reached
        self._seen = None  # (Candidate, stage angle) the running cycle last chose
        self._angle = None  # the stage's angle at the running cycle's last detection (read once)
        self._pause_asked: str | None = None  # request_pause's reason, seen before the next cycle
        self.refusal: FibrobotError | None = None  # why the last cycle could not start (paused "refused")

    # -- running --------------------------------------------------------------
    def run(self) -> dict:
        """Cycles until the goal is met, nothing graspable is left, or a fault pauses it; the report."""
        if self.state == "ended":
            raise BadInputError(f"this session has ended ({self.reason}): start a new one")
        self.state, self.reason, self.paused_for, self._pause_asked = "running", None, None, None
        station = self.station
        station.events.session_state.emit("running", self.goal.describe())
        self._progress()
        station.events.target.connect(self._chosen)
        station.events.detected.connect(self._detected)
        try:
            while self.state == "running":
                if (why := self._goal_met()) is not None:
                    self._end(why)
                    break
                self._one_cycle()
        finally:
            station.events.target.disconnect(self._chosen)
            station.events.detected.disconnect(self._detected)
        return self.report()

    def request_pause(self, why: str = "paused by the operator") -> None:
        """From any thread: the session pauses before its next cycle (the running one goes on; the
        station's ``abort()`` ends it)."""
        self._pause_asked = why

    @property
    def attempted(self) -> int:
        """The attempts that count towards ``max_attempts``: the cycles that came to a verdict (success or
        failure); one stopped or faulted before it is listed in :attr:`attempts` but not counted."""
        return sum(a.outcome in ("success", "failure") for a in self.attempts)

    def _goal_met(self) -> str | None:
        g = self.goal
        if g.until_success is not None and self.successes >= g.until_success:
            self.goal_met = True
            return f"goal met: {self.successes} of {self.attempted} attempts succeeded"
        if g.max_attempts is not None and self.attempted >= g.max_attempts:
            return f"{self.attempted} attempts made (at most {g.max_attempts}), {self.successes} succeeded"
        return None

    def _one_cycle(self) -> None:
        station = self.station
        if station.stopped:
            self._pause(f"stopped ({station.latch.reason}): press Resume, then resume the session", "stopped")
            return
        if self._pause_asked is not None:
            self._pause(f"{self._pause_asked}: resume the session to go on", "operator")
            return
        self._seen = self._angle = None
        try:
            result = station.cycle(supervised=self.supervised or None, exclude=self._skipped)
        except FibrobotError as exc:  # refused before anything moved, or could not be made
            self.refusal = exc
            self._pause(f"the cycle could not start: {exc}", "stopped" if station.stopped else "refused")
            return
        self.refusal = None
        self.cycles += 1
        try:
            self._after(result)
        finally:  # (after the session's state: a front end that hears of the cycle knows if more follow)
            self.on_cycle(result)

    def _after(self, result) -> None:
        station = self.station
        if result.outcome == "nothing":
            left = len(station.skips)
            self._end("nothing graspable left: " + (
                f"every remaining candidate is skipped ({left} on the skip list) or refused by the plan checks"
                if result.graspable else f"no graspable target found ({result.objects} objects seen)"))
            return
        attempt = self._attempt(result)
        self.attempts.append(attempt)
        if result.outcome == "success":
            self.successes += 1
        self._progress()
        if (why := needs_a_person(result)) is not None:
            self._pause(why, "fault" if result.safe_state or result.outcome == "fault" else
                        "stopped" if station.stopped else "operator")
        elif (why := self._not_released()) is not None:
            self._pause(why, "fault")
        elif result.outcome != "success" and attempt.where_um is None:
            self._pause(f"the cycle failed before it chose a target ({result.cause}): it would fail the same way "
                        "again; check the rig and resume", "fault")
        elif (why := self._goal_met()) is not None:
            self._end(why)

    def _attempt(self, result) -> Attempt:
        station = self.station
        seen, place = self._seen, None
        if seen is not None:
            try:
                angle = station.stage_angle_deg() if seen[1] is None else seen[1]
                place = place_of(seen[0], station.frames, angle)
            except FibrobotError as exc:  # (the stage cannot be read: the target cannot be placed)
                station.say(f"the target's place is unknown (the stage's angle: {exc})")
        skipped = result.outcome == "failure" and place is not None
        target_id = None if seen is None else seen[0].entry.get("id")
        attempt = Attempt(len(self.attempts) + 1, result.outcome, result.cause, target_id,
                          None if place is None else list(place.where_um), result.cycle_s, skipped)
        if skipped:
            entry = station.skips.add(place, result.cause or "failed", target_id, attempt.number)
            station.say(f"skipped for the rest of this sample: {entry.describe()}")
            if station.run is not None:
                station.run.event({"event": "target skipped", **entry.to_dict()})
        return attempt

    def _chosen(self, candidate) -> None:
        """The cycle's target (again after the stage's turn), with the stage angle it was seen at (None:
        unread, a reply lost: read after the cycle; an event handler must not raise into the cycle)."""
        try:
            angle = self.station.stage_angle_deg()
        except FibrobotError:
            angle = None
        self._seen = (candidate, angle)

    def _detected(self, _detection) -> None:
        self._angle = None  # (the stage may have turned to look again: read it again for this detection)

    def _skipped(self, candidate) -> str | None:
        """GraspCycle's exclude: why ``candidate`` is not chosen (None: it may be)."""
        if not len(self.station.skips):
            return None
        if self._angle is None:  # once per detection (a stage that cannot be read is the cycle's fault)
            self._angle = self.station.stage_angle_deg()
        entry = self.station.skips.find(place_of(candidate, self.station.frames, self._angle))
        return None if entry is None else f"failed earlier on this sample (attempt {entry.attempt}): {entry.cause}"

    def _not_released(self) -> str | None:
        station = self.station
        want = station.params.opening_um
        try:
            shut = {g: station.rig.grippers[g].opening_um() for g in station.grippers_in_use()}
        except FibrobotError as exc:
            return f"the grippers' openings cannot be read after the cycle ({exc}): check the controller, resume"
        shut = {g: o for g, o in shut.items() if o < RELEASED_SHARE * want}
        if not shut:
            return None
        return ("gripper " + ", ".join(f"{g} reads {o:.0f} µm open" for g, o in shut.items())
                + f" after the cycle where {want:g} µm was commanded: it did not release; free it (Devices: open), "
                "then resume the session")

    # -- state ------------------------------------------------------------------
    def _pause(self, why: str, kind: str) -> None:
        self.state, self.reason, self.paused_for = "paused", why, kind
        self.station.say(f"session paused: {why}")
        self.station.events.session_state.emit("paused", why)

    def _end(self, why: str) -> None:
        self.state, self.reason = "ended", why
        self.station.say(f"session ended: {why}")
        self.station.events.session_state.emit("ended", why)

    def _progress(self) -> None:
        self.station.events.session_progress.emit({"successes": self.successes, "attempts": self.attempted,
                                                   "until_success": self.goal.until_success,
                                                   "max_attempts": self.goal.max_attempts})

    def report(self) -> dict:
        return {"schema_version": SCHEMA_VERSION, "mode": self.station.mode, "state": self.state,
                "reason": self.reason, "paused_for": self.paused_for, "goal_met": self.goal_met,
                "until_success": self.goal.until_success,
                "max_attempts": self.goal.max_attempts, "successes": self.successes,
                "attempted": self.attempted, "cycles": self.cycles,
                "attempts": [a.to_dict() for a in self.attempts],
                "skipped": [e.to_dict() for e in self.station.skips.entries]}


def needs_a_person(result) -> str | None:
    """Why the session must wait for the operator after ``result`` (None: it may go on)."""
    unsafe = f"the safe state was not reached ({'; '.join(result.safe_state)})" if result.safe_state else ""
    if result.outcome == "fault":
        return f"a fault needs a person: {result.cause}" + (f"; {unsafe}" if unsafe else "") + \
            ": check the rig, then resume the session"
    if unsafe:
        return f"{unsafe} after {result.outcome} ({result.cause}): check the rig, then resume the session"
    if result.outcome == "aborted":
        return f"{result.cause}: press Resume if it was a stop, then resume the session"
    return None
