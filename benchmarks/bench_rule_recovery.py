"""A deliberately loose grasp rule recovered from recorded cycles of the simulated rig: dry-fiber trials
run with the straightness threshold opened from 150 degrees (30 degrees off the grasp line) to
``--theta-min`` (default 135: 45 degrees), recorded, then ``fibrobot record rules`` on the record.  The
simulator's jaws refuse a fiber that runs too far off their perpendicular (its own judge), which the
planner never consults: the failures come from the loose rule's picks, and the analysis says which rule
they point to and where its threshold should be.

    python benchmarks/bench_rule_recovery.py [--trials 200] [--theta-min 135]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from fibrobot_core.analysis.rule_outcomes import report_lines, rule_outcomes
from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.cli import main


def run(trials: int, theta_min: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FIBROBOT_DATA_DIR"] = str(Path(tmp) / "data")
        loose = Path(tmp) / "loose.toml"
        loose.write_text(f"[grasp_dry]\ntheta_min_deg = {theta_min}\n")
        t = time.perf_counter()
        status = main(["autograsp", "--sim", "--mode", "dry-fiber", "--trials", str(trials), "--params", str(loose),
                       "--run-dir", str(Path(tmp) / "runs"), "--json", str(Path(tmp) / "trials.json")])
        print(f"{trials} trials with theta_min {theta_min:g} deg (exit {status}) in {time.perf_counter() - t:.0f} s")
        record = MeasurementRecord(Path(tmp) / "runs" / "record.sqlite", read_only=True)
        try:
            advice = rule_outcomes(record.rows())
        finally:
            record.close()
        print("\n".join(report_lines(advice)))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--theta-min", type=float, default=135.0)
    a = ap.parse_args()
    run(a.trials, a.theta_min)
