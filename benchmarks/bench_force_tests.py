"""Force tests on the simulated rig scored against the simulator's own truth (issue 17's figures), the
sampling of force and position over the simulated 115200-baud lines and over TCP in real time, and
STOP ALL's latency while a test samples.

1. ``fibrobot measure --sim --kind K --trials N`` for bond-shear, tensile and bending: the median absolute
   relative error of the peak force and of the stiffness against the simulator's (its drawn bond
   strengths, fiber moduli and strengths), the share of failure modes named right (the standard's
   category of where a fiber truly broke; beside it, what failed: docs/measurements.md, "Scoring on the
   simulated rig"), a tensile break's measured distance from the jaw against the true one, the simulated
   cycle time (real stage speeds: the virtual clock counts the motion at its speed).
2. Sampling: W's force sensor and W.y read together by the recorder while W.y moves, on the real
   clock over the simulated MCS lines at 115200 baud (the line's byte time in wall time), then over
   TCP loopback to the simulated units' servers: the achieved rate and the skew between a sample's
   force and position midpoints; with ``--stops N``, N STOP ALLs at random moments while it samples.
3. With ``--stops N``: N STOP ALLs (``Station.stop_all``) at random moments of a test's pull on the
   simulated rig paced to real time, the test sampling in its cycle thread: the latency to the first
   stop on the wire, and each test ended stopped with its curve so far in the run folder and the record.

    python benchmarks/bench_force_tests.py [--trials 40] [--kinds bond-shear,tensile] [--sample-s 3]
        [--stops 20] [--stop-kind bond-shear]      (--trials 0: the measurements skipped)
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's package, whatever is installed

from fibrobot_core.cli import main  # noqa: E402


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
        print(f"  stiffness:  median |error| {100 * st.get('median_abs_rel_error', float('nan')):.1f} %, "
              f"max {100 * st.get('max', float('nan')):.1f} % (the load path's compliance from the sensor check "
              "subtracted; target 5 %)")
        check = report.get("sensor_check") or {}
        truth = check.get("truth") or {}
        for g in check.get("grippers", ()):
            true = truth.get(g["gripper"])
            print(f"  sensor check {g['gripper']}: compliance {1e3 * g['compliance_um_per_uN']:.4f} nm/µN"
                  + (f" (truth {1e3 * true:.4f}, {100 * (g['compliance_um_per_uN'] / true - 1):+.2f} %)"
                     if true else "")
                  + ("" if g["sensor_ratio"] is None else f"; {g['sensor']} reads {g['sensor_ratio']:.4f} of the "
                                                            "reference"))
        for key, what in (("strain_at_break", "strain at break"), ("stress", "stress at break (ribbon section)")):
            e = s.get(key) or {}
            if e:
                print(f"  {what}: median |error| {100 * e['median_abs_rel_error']:.1f} %, max {100 * e['max']:.1f} %")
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


STOP_LINE = re.compile(rb":S\d+\r?\n?")  # S<ch>: a stop (not SCLS, SZF, SPL, ...)


def stops_received_after(units: dict, t: float) -> dict:
    """Each simulated unit's receipt time (its own ``received_at``, monotonic) of its first stop command at
    or after ``t``; units that received none are left out."""
    out = {}
    for name, unit in units.items():
        n = min(len(unit.received), len(unit.received_at))  # (the two are appended one after the other)
        first = None
        for k in range(n - 1, max(unit.received.first_kept, unit.received_at.first_kept) - 1, -1):
            at = unit.received_at[k]
            if at < t:
                break
            if STOP_LINE.fullmatch(unit.received[k]):
                first = at
        if first is not None:
            out[name] = first
    return out


def _stop_all(controllers) -> None:
    """Every controller's stop_all at once, each from its own thread (as ``Rig.stop_all`` sends them)."""
    threads = [threading.Thread(target=c.stop_all) for c in controllers]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def _open_lines(kind: str, clock):
    """The two simulated units (0: manipulators, 1: grippers, stages, force sensors) and their drivers'
    controllers over ``kind``: "serial" (simulated 115200-baud lines) or "tcp" (each unit's TCP server on
    127.0.0.1, as the controller's Ethernet interface); returns (units, controllers, close)."""
    from fibrobot_core.hardware.mcs import McsController
    from fibrobot_core.hardware.transport import LineTransport
    from fibrobot_core.sim.mcs_simulator import default_unit

    units = {k: default_unit(k, clock, referenced=True) for k in (0, 1)}
    if kind == "serial":
        from fibrobot_core.sim.protocol_mcssim import register, unregister

        names = {k: f"bench-sampling-{k}" for k in units}
        urls = {k: register(names[k], units[k]) + "?baud=115200" for k in units}

        def take_down() -> None:
            for name in names.values():
                unregister(name)
    else:
        from fibrobot_core.sim.tcp_server import McsTcpServer

        servers = {k: McsTcpServer(units[k]) for k in units}
        for server in servers.values():
            server.start_in_thread()
        urls = {k: servers[k].url for k in units}

        def take_down() -> None:
            for server in servers.values():
                server.shutdown()
                server.server_close()
    ctls = {k: McsController(LineTransport(urls[k], timeout_s=0.5)) for k in units}

    def close() -> None:
        for c in ctls.values():
            c.transport.close()
        take_down()
    try:
        for c in ctls.values():
            c.connect()
    except BaseException:
        close()
        raise
    return units, ctls, close


LINES = {"serial": "two 115200-baud lines", "tcp": "TCP loopback, one connection per unit"}


def sampling(seconds: float, lines=("serial", "tcp"), stops: int = 20, seed: int = 1) -> None:
    """W's force sensor (unit 1, channel 6) and W.y (unit 0, channel 7), each unit on its own simulated
    115200-baud line, then each on its own TCP connection to its simulated unit, on the real clock, W.y
    moving at 20 µm/s while the recorder samples both; then ``stops`` STOP ALLs (both units' stop_all
    at once) at random moments while the recorder samples at the rate, from the call to the first stop
    the simulated units receive."""
    from fibrobot_core.automation.force_acquisition import CurveRecorder
    from fibrobot_core.clock import RealClock
    from fibrobot_core.hardware.axes import LinearAxis, SoftLimits
    from fibrobot_core.hardware.force_mcs import McsForceSensor
    from fibrobot_core.hardware.profile_force import McsForceSpec

    clock = RealClock()
    rng = random.Random(seed)
    for line in lines:
        units, ctls, close = _open_lines(line, clock)
        # a serial line's receipt is stamped when the command is written (the line model then times the
        # replies): the stop's own bytes on the wire are added to it; a TCP server stamps what it has received
        byte_s = 10.0 / 115200 if line == "serial" else 0.0
        try:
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
                print(f"sampling at {rate:g} Hz asked, real clock, force and position over {LINES[line]}: "
                      f"{len(rec.t_s)} samples at {rec.achieved_rate_hz:.0f} Hz; force-position skew max "
                      f"{rec.max_skew_ms:.2f} ms, p99 {p99:.2f} ms (target <= 5 ms)", flush=True)
                if stops:
                    _stops_while_sampling(units, ctls, sensor, axis, clock, rate, stops, rng, byte_s, line)
        finally:
            close()


def _stops_while_sampling(units, ctls, sensor, axis, clock, rate, n, rng, byte_s, line) -> None:
    from fibrobot_core.automation.force_acquisition import CurveRecorder

    rec = CurveRecorder(sensor, {"W.y": axis}, clock, rate_hz=rate)
    running = threading.Event()
    running.set()

    def sample() -> None:
        while running.is_set():
            rec.sample_for(0.05)
    sampler = threading.Thread(target=sample, name="sampler")
    sampler.start()
    latencies = []
    try:
        for _ in range(n):
            time.sleep(rng.uniform(0.02, 0.2))
            t_call = time.monotonic()
            _stop_all(ctls.values())
            got = stops_received_after(units, t_call)
            if len(got) == len(units):
                latencies.append(min(got.values()) - t_call + 4 * byte_s)  # (":S0\n": 4 bytes)
    finally:
        running.clear()
        sampler.join()
    lat = sorted(1000 * x for x in latencies)
    print(f"  STOP ALL while sampling at {rate:g} Hz asked ({rec.achieved_rate_hz:.0f} Hz achieved) over "
          f"{LINES[line]}: {len(lat)} of {n} stops on the wire; call to the first stop received: median "
          f"{statistics.median(lat):.2f} ms, max {max(lat):.2f} ms (target <= 20 ms)", flush=True)


def stops_during_tests(n: int, kind: str, seed: int, tmp: Path) -> None:
    """STOP ALL at random moments of a ``kind`` test's pull, on the simulated rig (in-process lines, no
    line time) paced to real time from the test's start, the test sampling in its cycle's worker thread
    as the application runs it: the latency from ``Station.stop_all`` to the first stop command the
    simulated controllers receive, and how each test ended (stopped, its curve so far in the run folder
    and the record, the safe state reached)."""
    from fibrobot_core.automation.force_tests import EXTRA_MANIPULATORS, MODE_OF_KIND, ForceTest
    from fibrobot_core.automation.run_folder import RunFolder
    from fibrobot_core.automation.test_curves import read_curve
    from fibrobot_core.calibration.run import CalibrationSettings
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station

    mode = MODE_OF_KIND[kind]
    station = Station(mode, calibration_settings=CalibrationSettings(grid=(4, 4, 3), validation=(4, 4, 2)),
                      data=DataDir(tmp / "stops-data"), also_needs=EXTRA_MANIPULATORS.get(kind, ()))
    run = RunFolder(tmp / "stops-runs", mode)
    station.use_run(run)
    clock = station.bench.clock
    units = station.bench.simulation.devices.units  # (a benchmark may look inside: the receipt times)
    rng = random.Random(seed)

    def pace_at_the_test(doc: dict) -> None:  # computation and motion up to the test unpaced: quicker
        if doc.get("event") == "test":
            clock.pace()
    station.events.log.connect(pace_at_the_test)
    first, every, rates, kept, safe, late, untested = [], [], [], 0, 0, 0, 0
    sample_seed = seed
    try:
        while len(first) < n and sample_seed < seed + 4 * n:
            sample_seed += 1
            station.new_sample(sample_seed)
            pulling = threading.Event()
            test = ForceTest(kind, on_samples=lambda d, f, pulling=pulling: pulling.set())
            box: dict = {}

            def cycle(s=sample_seed, test=test, box=box) -> None:
                try:
                    box["result"] = station.cycle(s, test=test)
                except Exception as exc:  # noqa: BLE001 - said below
                    box["error"] = exc
            worker = threading.Thread(target=cycle, name="cycle")
            worker.start()
            while worker.is_alive() and not pulling.wait(0.05):
                pass
            if not pulling.is_set():  # no test: the grasp did not hold
                worker.join()
                clock.unpace()
                untested += 1
                result = box.get("result")
                print(f"  sample {sample_seed}: no test ({box.get('error') or (result.outcome, result.cause)})",
                      flush=True)
                continue
            time.sleep(rng.uniform(0.05, 1.5))
            t_call = time.monotonic()
            station.stop_all("STOP ALL (benchmark)")
            got = stops_received_after(units, t_call)
            worker.join()
            clock.unpace()
            station.resume()
            result = box.get("result")
            t = None if result is None else result.test
            if t is None or not str(t.get("ended", "")).startswith("stopped"):
                late += 1  # the test had ended before the stop came (or the cycle failed)
                print(f"  sample {sample_seed}: the stop came after the test's end "
                      f"({box.get('error') or (t or {}).get('ended') or (result.outcome, result.cause)})", flush=True)
                continue
            first.append(1000 * (min(got.values()) - t_call) if got else float("nan"))
            every.append(1000 * (max(got.values()) - t_call) if len(got) == len(units) else float("nan"))
            rates.append(t["rate_hz"])
            columns, _ = read_curve(run.folder / t["curve_file"]) if t.get("curve_file") else ({"t_s": []}, None)
            rows = [r for r in run.record.tests() if r["curve_file"] == t.get("curve_file")]
            kept += bool(len(columns["t_s"]) == t["samples"] > 0 and rows and t["strength_role"] == "excluded")
            safe += result.outcome == "aborted" and result.safe_state == []
            print(f"  stop {len(first)}: {first[-1]:.2f} ms to the first stop, {every[-1]:.2f} ms to both "
                  f"controllers' ({t['samples']} samples kept)", flush=True)
    finally:
        station.events.log.disconnect(pace_at_the_test)
        run.close()
        station.close()
    f, e = sorted(first), sorted(every)
    print(f"STOP ALL during a {kind} test's pull (paced simulated rig, the test sampling at "
          f"{statistics.median(rates):.0f} Hz in its cycle thread), {len(f)} stops: call to the first stop on "
          f"the wire median {statistics.median(f):.2f} ms, max {max(f):.2f} ms; to both controllers' first "
          f"stop median {statistics.median(e):.2f} ms, max {max(e):.2f} ms (target <= 20 ms); tests ended "
          f"stopped with every sample in the run folder's curve file and the record: {kept}/{len(f)}; safe "
          f"state reached {safe}/{len(f)} ({late} stops came after the test's end, {untested} grasps did not "
          "hold: not counted)")


def run(trials: int, kinds: list[str], seed: int, sample_s: float, stops: int, stop_kind: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FIBROBOT_DATA_DIR"] = str(Path(tmp) / "data")
        if trials > 0:
            for kind in kinds:
                measure(kind, trials, seed, Path(tmp))
        if sample_s > 0:
            sampling(sample_s, stops=stops)
        if stops > 0:
            stops_during_tests(stops, stop_kind, seed, Path(tmp))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=40, help="trials of each kind (0: skip the measurements)")
    ap.add_argument("--kinds", default="bond-shear,tensile,bending")
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--sample-s", type=float, default=3.0, help="seconds of real-time sampling (0: skip)")
    ap.add_argument("--stops", type=int, default=0,
                    help="STOP ALLs timed while sampling, and during tests on the paced simulated rig (0: none)")
    ap.add_argument("--stop-kind", default="bond-shear", choices=("bond-shear", "tensile", "bending"),
                    help="the test the STOP ALLs come during")
    a = ap.parse_args()
    run(a.trials, a.kinds.split(","), a.seed, a.sample_s, a.stops, a.stop_kind)
