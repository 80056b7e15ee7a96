"""Force tests run as trials on the simulated rig, or on the sample on a real rig's stage, and their report
(``fibrobot measure``).

The report (schema_version 1)::

    {"schema_version": 1, "kind", "mode", "trials", "attempted", "tested",
     "tests": [{"seed", "outcome", "cause", "peak_force_uN", "stiffness_N_per_m",
                "displacement_at_break_um", "work_to_break_nJ", "failure_mode", "why", "strength_role",
                "params", "rate_hz", "max_skew_ms", "curve_file", ..., "truth": {...}}],
     "summary": {"peak_force_uN": {count, mean, median, std, mean_ci, median_ci},
                 "weibull": {shape, scale, n, n_censored} | null, "failure_modes": {MODE: COUNT}},
     "scoring": {...} (simulated rig: the measurement against the simulator's truth), "stopped", "ended"}

A trial is a cycle with its grasp; the test runs only after a grasp that held (``tested`` counts those).  A test
a stop or a fault cut short is in ``tests`` with its curve so far and ``interrupted`` (why), not in ``tested``.
"""

from __future__ import annotations

import numpy as np

from fibrobot_core.analysis.strength_stats import summary, weibull_fit
from fibrobot_core.automation.force_tests import MODE_OF_KIND, ForceTest
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.station.trials import run_trials

SCHEMA_VERSION = 1


def run_measurements(station, kind: str, trials: int, *, seed: int = 0, params=None) -> dict:
    """``trials`` cycles each followed by a ``kind`` test on fresh simulated samples; the report."""
    if station.mode != MODE_OF_KIND.get(kind, station.mode):
        raise BadInputError(f"a {kind} test runs in the {MODE_OF_KIND[kind]} mode; the station is in {station.mode}")
    results: list = []
    trial_report = run_trials(station, trials, seed=seed, make_test=lambda: ForceTest(kind, params),
                              on_result=lambda s, result: results.append((s, result)))
    return measurement_report(kind, station.mode, trials, trial_report, results)


def run_on_stage(station, kind: str, n: int, *, params=None) -> dict:
    """``n`` cycles on the sample on the stage (a real rig's), each followed by a ``kind`` test; the report.
    It ends early, in the safe state, at a stop, a fault or when nothing graspable is left."""
    results: list = []
    stopped = ended = None
    for _ in range(n):
        if station.stopped:
            stopped = station.latch.reason
            break
        try:
            result = station.cycle(None, test=ForceTest(kind, params))
        except FibrobotError as exc:  # refused: nothing moved
            ended = str(exc)
            break
        if result.outcome == "nothing":
            ended = "nothing graspable is left on the stage"
            break
        results.append((None, result))
        if result.outcome in ("fault", "aborted"):
            ended = f"{result.outcome}: {result.cause}"
            break
    return measurement_report(kind, station.mode, n, {"stopped": stopped, "ended": ended}, results)


def measurement_report(kind: str, mode: str, trials: int, trial_report: dict, results: list) -> dict:
    """The report of a measuring run from its cycles' results (:class:`CycleResult`)."""
    tests = []
    for seed, result in results:
        row = {"seed": seed, "outcome": result.outcome, "cause": result.cause}
        if result.test is not None:
            row.update({k: v for k, v in result.test.items() if k != "metadata"})
        tests.append(row)
    tested = [t for t in tests if "failure_mode" in t and not t.get("interrupted")]  # (a stopped test: not judged)
    return {"schema_version": SCHEMA_VERSION, "kind": kind, "mode": mode, "trials": trials,
            "attempted": len(tests), "tested": len(tested), "tests": tests, "summary": summarise(tested),
            "scoring": score(tested), "stopped": trial_report.get("stopped"), "ended": trial_report.get("ended")}


def summarise(tested: list[dict]) -> dict:
    modes: dict[str, int] = {}
    for t in tested:
        modes[t["failure_mode"]] = modes.get(t["failure_mode"], 0) + 1
    values = [t for t in tested if t.get("strength_role") in ("value", "censored") and t.get("peak_force_uN")
              and not t.get("excluded")]
    peaks = [t["peak_force_uN"] for t in values]
    out = {"failure_modes": modes, "peak_force_uN": None, "weibull": None}
    if peaks:
        s = summary(np.array(peaks, dtype=float))
        out["peak_force_uN"] = {"count": s.count, "mean": _r(s.mean), "median": _r(s.median), "std": _r(s.std),
                                "mean_ci": None if s.mean_ci is None else [_r(v) for v in s.mean_ci],
                                "median_ci": None if s.median_ci is None else [_r(v) for v in s.median_ci]}
        censored = np.array([t["strength_role"] == "censored" for t in values])
        try:
            w = weibull_fit(np.array(peaks, dtype=float), censored)
            out["weibull"] = {"shape": _r(w.shape), "scale_uN": _r(w.scale), "n": w.n, "n_censored": w.n_censored}
        except FibrobotError as exc:
            out["weibull"] = {"not_fitted": str(exc)}
    return out


def score(tested: list[dict]) -> dict | None:
    """The measurements against the simulator's truth (simulated rig only): median absolute relative
    errors of the peak force and the stiffness, and the share of failure modes named right -- against the
    standard's category of where the test truly failed (``failure_mode_right``: a fiber break within the
    standard's distance of a jaw is a break at the jaw, whatever broke it), and against what failed
    (``mechanism_right``: the simulator's own account, a span break near a jaw counting as a fiber break).
    docs/measurements.md, "Scoring on the simulated rig", says why both."""
    scored = [t for t in tested if t.get("truth")]
    if not scored:
        return None

    def rel(key: str, truth_key: str) -> dict | None:
        errs = [abs(t[key] / t["truth"][truth_key] - 1.0) for t in scored
                if t.get(key) is not None and t["truth"].get(truth_key)]
        if not errs:
            return None
        return {"n": len(errs), "median_abs_rel_error": _r(float(np.median(errs)), 5), "max": _r(max(errs), 5)}

    def named(truth_key: str) -> tuple[float, dict[str, int]]:
        right, confusion = 0, {}
        for t in scored:
            truth = t["truth"].get(truth_key, t["truth"]["failure_mode"])
            if t["failure_mode"] == truth:
                right += 1
            else:
                key = f"{truth} -> {t['failure_mode']}"
                confusion[key] = confusion.get(key, 0) + 1
        return _r(right / len(scored), 4), confusion

    by_standard, confusion = named("standard_failure_mode")
    by_mechanism, mechanism_confusion = named("failure_mode")
    return {"n": len(scored), "peak_force": rel("peak_force_uN", "peak_force_uN"),
            "stiffness": rel("stiffness_N_per_m", "stiffness_N_per_m"),
            "bending_EI": rel("bending_EI_Nm2", "bending_EI_Nm2"),
            "strain_at_break": rel("strain_at_break", "strain_at_break"), "stress": rel("stress_MPa", "stress_MPa"),
            "failure_mode_right": by_standard, "failure_mode_confusion": confusion,
            "mechanism_right": by_mechanism, "mechanism_confusion": mechanism_confusion}


def _r(v, nd: int = 3):
    return None if v is None else round(float(v), nd)
