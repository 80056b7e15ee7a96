"""Unattended trials on the simulated rig (``fibrobot autograsp --sim``): a new sample per trial, a report.

Each cycle gets a newly generated sample on the same simulated rig (same
cameras, so one calibration serves the whole run): it is detected, one
graspable target is attempted, and the outcome recorded.  Scenes in which
nothing is judged graspable are counted and skipped.  The run stops when
``trials`` targets have been attempted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.errors import BadInputError, FibrobotError

SCHEMA_VERSION = 1
FAILURE_KEYS = ("nothing in the jaws", "did not come up", "did not break", "lost the target", "outside the rotary",
                "would come within",
                "below the glass", "keep-out", "soft limits")
CAUSE_CHARS = 80  # a cause without a known key is counted by its first sentence, cut to this


@dataclass
class CycleRow:
    seed: int
    outcome: str
    cause: str | None
    cycle_s: float
    compute_s: float
    result: object = field(repr=False, default=None)

    def to_dict(self) -> dict:
        return {"seed": self.seed, "outcome": self.outcome, "cause": self.cause, "cycle_s": round(self.cycle_s, 3),
                "compute_s": round(self.compute_s, 4)}


def cause_key(result) -> str:
    """A short, countable name of why a cycle failed."""
    cause = result.cause or result.outcome
    if result.judge:
        failed = sorted({f"{j['gripper']} {j['failed']}" for j in result.judge if not j["holds"]})
        if failed and result.outcome == "failure" and "did not" in cause:
            return ("bond not broken" if "bond" in cause else "not lifted") + ": " + ", ".join(failed)
    for short in FAILURE_KEYS:
        if short in cause:
            return short
    if result.outcome in ("fault", "aborted"):  # the step and the kind of fault (the whole cause is in the rows)
        step, _, rest = cause.partition(": ")
        return f"{result.outcome}: {step}" + (f": {_fault_kind(rest)}" if rest else "")
    return cause.split(";")[0][:CAUSE_CHARS]


def _fault_kind(text: str) -> str:
    for kind in ("connection lost", "no reply", "controller error", "not a valid reply", "garbled", "took longer",
                 "was stopped", "reference", "did not finish"):
        if kind in text:
            return kind
    return text.split(";")[0][:CAUSE_CHARS]


def run_trials(station, n: int, *, seed: int = 0, max_scenes: int | None = None, before_cycle=None,
               make_test=None, on_result=None) -> dict:
    """``n`` attempted cycles on fresh samples of ``station`` (a simulated one); the report.  ``make_test()``:
    a new force test for each cycle (``fibrobot measure``); ``on_result(seed, result)``: each attempted cycle's."""
    if not station.simulated:
        raise BadInputError(f"rig profile {station.profile.source} names real devices: unattended trials on "
                            "generated scenes run on the simulated rig only")
    if n < 1:
        raise BadInputError(f"the number of trials must be at least 1; got {n}")
    rows, scenes, objects, graspable = [], 0, 0, 0
    max_scenes = max_scenes or 5 * n + 10
    attempted = k = 0
    stopped = ended = None
    while attempted < n and scenes < max_scenes:
        if station.stopped:  # STOP ALL or Ctrl-C: the cycle in progress ended in the safe state
            stopped = station.latch.reason
            break
        s = seed + k
        k += 1
        try:
            station.new_sample(s)
        except FibrobotError as exc:  # (the station reached the safe state and said so)
            result = station.attempt_failed(s, "new sample", exc)
            attempted += 1
            rows.append(CycleRow(s, result.outcome, result.cause, 0.0, 0.0, result))
            station.say(f"scene {s}: {result.outcome} - {result.cause} [{attempted}/{n}]")
            continue
        if before_cycle is not None:
            before_cycle(s)
        try:
            result = station.cycle(s, test=None if make_test is None else make_test())
        except FibrobotError as exc:  # refused (stopped meanwhile, or the rig cannot cycle): nothing moved
            if station.stopped:
                stopped = station.latch.reason
            else:
                ended = str(exc)
            break
        scenes += 1
        objects += result.objects
        graspable += result.graspable
        if result.outcome == "nothing":
            station.say(f"scene {s}: nothing graspable ({result.objects} objects), skipped")
            continue
        attempted += 1
        rows.append(CycleRow(s, result.outcome, result.cause, result.cycle_s, result.compute_s, result))
        if on_result is not None:
            on_result(s, result)
        station.say(f"scene {s}: {result.outcome}{'' if not result.cause else ' - ' + result.cause} "
                    f"({result.cycle_s:.1f} s, compute {result.compute_s:.2f} s) [{attempted}/{n}]")
    report = trials_report(station.mode, rows, scenes, objects, graspable, n)
    if stopped is None and station.stopped:
        stopped = station.latch.reason
    report["stopped"] = stopped  # None: not stopped
    report["ended"] = ended  # why the trials ended before their count (a refused cycle); None: they did not
    return report


def trials_report(mode: str, rows: list[CycleRow], scenes: int, objects: int, graspable: int, trials: int) -> dict:
    successes = sum(r.outcome == "success" for r in rows)
    failures: dict[str, int] = {}
    for r in rows:
        if r.outcome != "success":
            key = cause_key(r.result)
            failures[key] = failures.get(key, 0) + 1
    return {
        "schema_version": SCHEMA_VERSION, "mode": mode, "trials": trials, "scenes": scenes,
        "graspable_fraction": round(graspable / objects, 4) if objects else 0.0,
        "success_rate": round(successes / len(rows), 4) if rows else 0.0,
        "successes": successes, "failures": failures,
        "mean_cycle_s": round(float(np.mean([r.cycle_s for r in rows])), 3) if rows else 0.0,
        "mean_compute_s": round(float(np.mean([r.compute_s for r in rows])), 4) if rows else 0.0,
        "cycles": [r.to_dict() for r in rows],
    }
