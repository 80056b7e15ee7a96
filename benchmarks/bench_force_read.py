"""Force sensor read rate: how many GF reads per second the real driver gets from the simulated MCS.

    python benchmarks/bench_force_read.py [--seconds 2]

McsForceSensor.read() (GF through McsController, parsed, converted, calibrated, stamped on the rig
clock) against a simulated controller unit on an in-process ``mcssim://`` line that models an
RS-232 link at the given baud rate, 8N1 (each byte 10 bits; the command reaches the controller
after its last byte, the reply comes back at the line's byte rate: protocol_mcssim), in wall
time on the real clock; and without the line model (the driver's own cost).  Also the NI-DAQmx
sensor on the simulated DAQ (in-process: the driver's cost only).  Prints figures only.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fibrobot_core.clock import RealClock  # noqa: E402
from fibrobot_core.hardware.force_daq import DaqForceSensor  # noqa: E402
from fibrobot_core.hardware.force_mcs import McsForceSensor  # noqa: E402
from fibrobot_core.hardware.mcs import McsController  # noqa: E402
from fibrobot_core.hardware.profile_force import DaqForceSpec, McsForceSpec  # noqa: E402
from fibrobot_core.hardware.transport import LineTransport  # noqa: E402
from fibrobot_core.sim.daq import SimForceTransducer, SimulatedDaq  # noqa: E402
from fibrobot_core.sim.mcs_simulator import default_unit  # noqa: E402
from fibrobot_core.sim.protocol_mcssim import register, unregister  # noqa: E402

SPEC = McsForceSpec(name="W force", attached_to="W", controller="mcs1", channel=6, range_uN=20_000.0,
                    max_rate_hz=100.0)


def _time_reads(sensor, seconds: float) -> tuple[int, float, list[float]]:
    latencies = []
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < seconds:
        sample = sensor.read()
        latencies.append(sample.t_received_s - sample.t_sent_s)
        n += 1
    return n, time.perf_counter() - t0, latencies


def bench_mcs(baud: int | None, seconds: float) -> None:
    clock = RealClock()
    sim = default_unit(1, clock, referenced=True)
    name = f"bench-force-{baud}"
    url = register(name, sim) + (f"?baud={baud}" if baud else "")
    ctl = McsController(LineTransport(url, baudrate=baud or 115200, timeout_s=0.5))
    try:
        ctl.connect()
        sensor = McsForceSensor(SPEC, ctl, clock)
        sensor.tare()
        sim.channels[6].force.load_uN = lambda: 1234.5  # then loaded: replies such as ":F6,12345\n"
        n, elapsed, lat = _time_reads(sensor, seconds)
        command, reply = sim.log[-1]
        line_ms = (len(command) + len(reply)) * 10 / baud * 1000 if baud else 0.0
        what = f"{baud} baud" if baud else "no line model"
        ceiling = f", the line's own ceiling {1000 / line_ms:.0f} reads/s ({line_ms:.2f} ms per exchange: " \
                  f"{len(command)} + {len(reply)} bytes)" if baud else ""
        print(f"MCS GF over {what}: {n / elapsed:.0f} reads/s ({n} reads in {elapsed:.2f} s); per read "
              f"median {statistics.median(lat) * 1000:.3f} ms, 95th percentile "
              f"{sorted(lat)[int(0.95 * len(lat))] * 1000:.3f} ms{ceiling}")
    finally:
        ctl.transport.close()
        unregister(name)


def bench_daq(seconds: float) -> None:
    clock = RealClock()
    daq = SimulatedDaq(clock=clock)
    daq.attach("sim/ai0", SimForceTransducer(load_uN=lambda: 500.0, noise_V=0.001))
    spec = DaqForceSpec(name="probe force", attached_to="probe", device="sim", channel="ai0",
                        sensitivity_uN_per_V=1000.0, range_uN=5000.0, max_rate_hz=1000.0)
    sensor = DaqForceSensor(spec, clock, daq)
    n, elapsed, _lat = _time_reads(sensor, seconds)
    print(f"NI-DAQmx sensor on the simulated DAQ (in-process, the driver's cost only): {n / elapsed:.0f} reads/s")
    sensor.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="how long each measurement reads (default 2 s)")
    args = ap.parse_args()
    print(f"python {sys.version.split()[0]}; each figure from {args.seconds:g} s of back-to-back reads")
    for baud in (115200, 9600, None):
        bench_mcs(baud, args.seconds)
    bench_daq(args.seconds)


if __name__ == "__main__":
    main()
