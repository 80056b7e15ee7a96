"""A light's set through the real serial ASCII driver against the simulated
LED controller of the built-in profile (its DC4100 commands), in process.

    python benchmarks/bench_lights.py [N]

Prints the wall time of one set (the set command, its error query, on/off,
its error query, the read-back) and the commands it sends, over N sets
(default 200).  On a real controller each exchange adds the line's and the
device's time; this is the driver's own cost.
"""

from __future__ import annotations

import statistics
import sys
import time

from fibrobot_core.hardware.profile import load_profile
from fibrobot_core.sim.devices import SimulatedDevices


def main(n: int = 200) -> None:
    devices = SimulatedDevices.open(load_profile())
    try:
        light, led = devices.rig.backlight, devices.led_controller
        sent = len(led.received)
        times = []
        for i in range(n):
            t0 = time.perf_counter()
            light.set_intensity_percent(float(i % 101))
            times.append(time.perf_counter() - t0)
        print(f"{n} sets: median {statistics.median(times) * 1e6:.0f} µs, max {max(times) * 1e6:.0f} µs, "
              f"{(len(led.received) - sent) / n:.1f} commands each")
    finally:
        devices.close()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
