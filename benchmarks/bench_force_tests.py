"""Force tests on the simulated rig scored against the simulator's own truth (issue 17's figures), and
the sampling of force and position over the simulated 115200-baud line in real time.

1. ``fibrobot measure --sim --kind K --trials N`` for bond-shear, tensile and bending: the median absolute
   relative error of the peak force and of the stiffness against the simulator's (its drawn bond
   strengths, fiber moduli and strengths), the share of failure modes named right (the standard's
   category of where a fiber truly broke; beside it, what failed: docs/measurements.md, "Scoring on the
   simulated rig"), a tensile break's measured distance from the jaw against the true one, the simulated
   cycle time (real stage speeds: the virtual clock counts the motion at its speed).
2. Sampling: W's force sensor and W.y read together by the recorder while W.y moves, on the real
   clock over the simulated MCS line at 115200 baud (the line's byte time in wall time): the achieved
   rate and the largest skew between a sample's force and position midpoints.

    python benchmarks/bench_force_tests.py [--trials 40] [--kinds bond-shear,tensile]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from fibrobot_core.cli import main


def measure(kind: str, trials: int, seed: int, tmp: Path) -> None:
    out = tmp / f"{kind}.json"
    t = time.perf_counter()
    status = main(["measure", "--sim", "--kind", kind, "--trials", str(trials), "--seed", str(seed),
                   "--run-dir", str(tmp / f"runs-{kind}"), "--json", str(out)])
    wall = time.perf_counter() - t
    report = json.loads(out.read_text())
    s = report["scoring"] or {}
    cycles = []
    for run_file in (tmp / f"runs-{kind}").glob("*/cycles.jsonl"):
        cycles += [json.loads(line) for line in run_file.read_text().splitlines()]
    tested = [c for c in cycles if c.get("test")]
    print(f"{kind}: {report['tested']} tests of {report['attempted']} attempted (exit {status}, {wall:.0f} s wall)")
    if s:
        pf, st = s.get("peak_force") or {}, s.get("stiffness") or {}
        print(f"  peak force: median |error| {100 * pf.get('median_abs_rel_error', float('nan')):.2f} %, "
              f"max {100 * pf.get('max', float('nan')):.2f} %  (target: median <= 3 %)")
        print(f"  stiffness:  median |error| {100 * st.get('median_abs_rel_error', float('nan')):.1f} % "
              "(the measured slope is the specimen in series with the rig's gripper and sensor springs; no "
              "compliance calibration subtracts them yet; target 5 %)")
        ei = s.get("bending_EI") or {}
        if ei:
            print(f"  bending EI: median |error| {100 * ei['median_abs_rel_error']:.1f} %, max {100 * ei['max']:.1f} % "
                  "(target 10 %)")
        print(f"  failure mode right (the standard's category of the true break's place): "
              f"{100 * s['failure_mode_right']:.0f} % of {s['n']}  (target >= 95 %); "
              f"confusions {s['failure_mode_confusion'] or 'none'}")
        if "mechanism_right" in s:
            print(f"  what failed (the simulator's mechanism) named right: {100 * s['mechanism_right']:.0f} %; "
                  f"confusions {s['mechanism_confusion'] or 'none'}")
        located = [t for t in report["tests"] if "distance_from_jaw_um" in (t.get("break") or {})
                   and "break_distance_from_jaw_um" in (t.get("truth") or {})]
        if located:
            errs = sorted(t["break"]["distance_from_jaw_um"] - t["truth"]["break_distance_from_jaw_um"]
                          for t in located)
            print(f"  break's distance from the jaw, measured - true, over {len(located)} breaks: median "
                  f"{statistics.median(errs):+.1f} µm, range {errs[0]:+.1f} .. {errs[-1]:+.1f} µm")
    if tested:
        print(f"  cycle with its test (simulated time, real stage speeds): median "
              f"{statistics.median(c['cycle_s'] for c in tested):.1f} s")
        rates = [c["test"]["rate_hz"] for c in tested]
        print(f"  sampling on the virtual clock: {min(rates):.0f}-{max(rates):.0f} Hz")
    summary = report["summary"]
    print(f"  failure modes {summary['failure_modes']}; peak force {summary['peak_force_uN']}; "
          f"Weibull {summary['weibull']}")


def sampling(seconds: float) -> None:
    """W's force sensor (unit 1, channel 6) and W.y (unit 0, channel 4) each on its own 115200-baud
    simulated line, on the real clock, W.y moving at 20 µm/s while the recorder samples both."""
    from fibrobot_core.automation.force_acquisition import CurveRecorder
    from fibrobot_core.clock import RealClock
    from fibrobot_core.hardware.axes import LinearAxis, SoftLimits
    from fibrobot_core.hardware.force_mcs import McsForceSensor
    from fibrobot_core.hardware.mcs import McsController
    from fibrobot_core.hardware.profile_force import McsForceSpec
    from fibrobot_core.hardware.transport import LineTransport
    from fibrobot_core.sim.mcs_simulator import default_unit
    from fibrobot_core.sim.protocol_mcssim import register, unregister

    clock = RealClock()
    units = {k: default_unit(k, clock, referenced=True) for k in (0, 1)}
    names = {k: f"bench-sampling-{k}" for k in units}
    ctls = {k: McsController(LineTransport(register(names[k], units[k]) + "?baud=115200", timeout_s=0.5))
            for k in units}
    try:
        for c in ctls.values():
            c.connect()
        spec = McsForceSpec(name="W force", attached_to="W", controller="mcs1", channel=6, range_uN=20_000.0,
                            max_rate_hz=1000.0)
        sensor = McsForceSensor(spec, ctls[1], clock)
        axis = LinearAxis("W.y", ctls[0], 7, SoftLimits(-10_000.0, 10_000.0), clock=clock, speed=20.0)
        axis.apply_speed()
        for rate in (100.0, 1000.0):
            status = axis.move_to_um(axis.position() - 20.0 * seconds)
            rec = CurveRecorder(sensor, {"W.y": axis}, clock, rate_hz=rate)
            try:
                status.wait(seconds + 10.0, check=rec.during(), poll_s=0.0)
            finally:
                axis.stop()
            skews = sorted(rec.skew_s)
            p99 = skews[int(0.99 * (len(skews) - 1))] * 1000 if skews else float("nan")
            print(f"sampling at {rate:g} Hz asked, real clock, force and position on two 115200-baud lines: "
                  f"{len(rec.t_s)} samples at {rec.achieved_rate_hz:.0f} Hz; force-position skew max "
                  f"{rec.max_skew_ms:.2f} ms, p99 {p99:.2f} ms (target <= 5 ms)")
    finally:
        for k, c in ctls.items():
            c.transport.close()
            unregister(names[k])


def run(trials: int, kinds: list[str], seed: int, sample_s: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FIBROBOT_DATA_DIR"] = str(Path(tmp) / "data")
        for kind in kinds:
            measure(kind, trials, seed, Path(tmp))
        if sample_s > 0:
            sampling(sample_s)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--kinds", default="bond-shear,tensile,bending")
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--sample-s", type=float, default=3.0, help="seconds of real-time sampling (0: skip)")
    a = ap.parse_args()
    run(a.trials, a.kinds.split(","), a.seed, a.sample_s)
