"""Automated grasp figures (issue 7) on the simulated rig, at SPEC 8's stage speeds.

    python benchmarks/bench_autograsp.py [--attempts 40] [--soak 200] [--modes wet,dry-fiber,bond]

Per mode: success among attempted graspable targets, the graspable
fraction of the scenes' objects, the time per cycle (simulated motion plus
computation) and the computation alone.  Then the fault soak: cycles of
the dry-fiber sequence with 1% dropped replies and 1% garbled lines on
every controller and a disconnect every 50 cycles (the cable plugged back
in before the next): crashes, commanded targets outside the soft limits,
records lost, faulted cycles and whether each ended in the safe state with
its fault named.  Collisions: the grippers' true tips are checked against
each other whenever a manipulator's move ends (the motion checker refuses
paths that would meet; this counts what the simulator saw).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.automation.run_folder import RunFolder  # noqa: E402
from fibrobot_core.station.station import Station  # noqa: E402


class CollisionWatch:
    """Pairwise distances of the grippers' true tips (stage frame) at every settled manipulator move."""

    def __init__(self, auto, min_um: float = 150.0):
        self.auto, self.min_um, self.closest = auto, min_um, np.inf
        self.collisions = 0
        sim = auto.bench.simulation
        for unit in {id(u): u for u in auto.bench.simulation.devices.units.values()}.values():
            unit.on_settled.append(lambda ch, pos: self.check())
        self.sim = sim

    def check(self) -> None:
        names = [g for g in ("N", "S", "W") if g in self.auto.bench.rig.manipulators]
        tips = {g: self.sim.true_tip_um(g) for g in names}
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                d = float(np.hypot(*(tips[a] - tips[b])[:2]))
                if d < self.closest:
                    self.closest, self.closest_pair = d, (a, b, np.round(tips[a], 0), np.round(tips[b], 0))
                if d < self.min_um:
                    self.collisions += 1


class LimitWatch:
    """Absolute moves the controllers received outside the profile's soft limits: the commands the logs
    still hold when it starts, then each one as it comes (the simulators' logs keep the newest only)."""

    def __init__(self, auto):
        self.bad = 0
        self.by_channel = {(spec.controller, spec.channel): spec for spec in auto.bench.rig.profile.axes}
        for ctl, sim in auto.bench.simulation.devices.units.items():
            if sim.log.first_kept:
                print(f"  limit watch: the first {sim.log.first_kept} commands to {ctl} are no longer logged")
            for line, _reply in sim.log:
                self.check(ctl, line)
            sim.on_command.append(lambda line, ctl=ctl: self.check(ctl, line))

    def check(self, ctl: str, line: bytes) -> None:
        m = re.match(rb":MPA(\d+),(-?\d+)", line)
        if m:
            spec = self.by_channel.get((ctl, int(m.group(1))))
            if spec is not None:
                v = spec.direction * int(m.group(2)) / 1000.0
                self.bad += not spec.limits[0] - 1e-6 <= v <= spec.limits[1] + 1e-6


def mode_figures(mode: str, attempts: int, calibration: Path | None, seed: int) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        run = RunFolder(Path(tmp), mode)
        t0 = time.perf_counter()
        auto = Station(mode, calibration=calibration, run=run)
        setup = time.perf_counter() - t0
        watch = CollisionWatch(auto)
        limits = LimitWatch(auto)
        t1 = time.perf_counter()
        report = auto.trials(attempts, seed=seed)
        wall = time.perf_counter() - t1
        violations = limits.bad
        records = run.record.db.execute("SELECT COUNT(*) FROM handled").fetchone()[0]
        auto.close()
        run.close()
    cycles = report["cycles"]
    times = np.array([c["cycle_s"] for c in cycles])
    compute = np.array([c["compute_s"] for c in cycles])
    print(f"{mode}: {report['successes']}/{len(cycles)} succeeded ({100 * report['success_rate']:.1f}%), "
          f"{report['scenes']} scenes, graspable fraction {report['graspable_fraction']:.2f}; "
          f"cycle mean {times.mean():.2f} s (median {np.median(times):.2f}, max {times.max():.2f}); "
          f"compute mean {compute.mean():.3f} s (max {compute.max():.3f}); failures {report['failures']}; "
          f"collisions {watch.collisions} (closest tips {watch.closest:.0f} µm), limit violations {violations}, "
          f"records {records}/{len(cycles)}; wall {wall:.0f} s for the cycles (+{setup:.0f} s setup)")
    return calibration


def soak(n_cycles: int, calibration: Path | None, seed: int, disconnect_every: int = 50) -> None:
    from fibrobot_core.sim.mcs_simulator import Faults

    with tempfile.TemporaryDirectory() as tmp:
        run = RunFolder(Path(tmp), "dry-fiber")
        auto = Station("dry-fiber", calibration=calibration, run=run)
        watch = CollisionWatch(auto)
        limits = LimitWatch(auto)
        sims = auto.bench.simulation.devices.units
        for k, sim in enumerate(sims.values()):
            sim.faults = Faults(drop_reply=0.01, garble=0.01, seed=seed + k)
        crashes = faulted = named = safe = attempted = 0
        causes: dict[str, int] = {}
        t0 = time.perf_counter()
        for i in range(n_cycles):
            s = seed + i
            try:
                auto.new_sample(s)
                if i and i % disconnect_every == 0:  # a disconnect somewhere in this cycle
                    sim = sims["mcs0"]
                    sim.faults.disconnect_after = sim._count + 60
                result = auto.cycle(s)
            except Exception as exc:  # noqa: BLE001 -- the soak counts whatever escapes
                crashes += 1
                print(f"  cycle {i}: escaped: {type(exc).__name__}: {exc}")
                for sim in sims.values():
                    sim.faults.disconnect_after = None
                continue
            for sim in sims.values():  # the cable is plugged back in; recovery is the next cycle's job
                sim.faults.disconnect_after = None
            if result.outcome != "nothing":
                attempted += 1
            if result.outcome == "fault":
                faulted += 1
                named += bool(result.cause)
                safe += result.safe_state is not None
                key = result.cause.split(":")[0] + ": " + result.cause.split(":")[-1].strip()[:60]
                causes[key] = causes.get(key, 0) + 1
        wall = time.perf_counter() - t0
        violations = limits.bad
        records = run.record.db.execute("SELECT COUNT(*) FROM handled").fetchone()[0]
        ok = run.record.integrity_ok()
        auto.close()
        run.close()
    print(f"fault soak: {n_cycles} dry-fiber cycles, 1% dropped replies, 1% garbled lines, a disconnect every 50 "
          f"cycles: {crashes} crashes, {violations} commands outside the soft limits, {watch.collisions} "
          f"collisions; {attempted} attempted, {records} in the record (integrity {'ok' if ok else 'BAD'}); "
          f"{faulted} faulted cycles, {named} with the fault named, {safe} through the safe state; causes {causes}; "
          f"wall {wall:.0f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--attempts", type=int, default=40)
    ap.add_argument("--soak", type=int, default=200)
    ap.add_argument("--modes", default="wet,dry-fiber,bond")
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--disconnect-every", type=int, default=50)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cal_tmp:
        cals = {}
        for mode in args.modes.split(","):
            rig = "top" if mode == "wet" else "stereo"
            if rig not in cals:
                cals[rig] = _calibrate("wet" if rig == "top" else "bond", Path(cal_tmp) / rig)
            mode_figures(mode, args.attempts, cals[rig], args.seed)
        if args.soak:
            soak(args.soak, cals.get("stereo") or _calibrate("bond", Path(cal_tmp) / "stereo"), args.seed,
                 args.disconnect_every)


def _calibrate(mode: str, folder: Path) -> Path:
    from fibrobot_core.calibration.store import CalibrationStore

    t = time.perf_counter()
    auto = Station(mode)  # calibrates the simulated rig (full grid)
    store = CalibrationStore(folder)
    for cal in auto.calibrations.values():
        store.save(cal.document)
    auto.close()
    print(f"calibrated the {'top' if mode == 'wet' else 'stereo'} rig in {time.perf_counter() - t:.0f} s")
    return folder


if __name__ == "__main__":
    main()
