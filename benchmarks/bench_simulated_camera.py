"""Speed of the simulated cameras' realistic rendering (issue 15) on full 2452 x 2056 frames.

    python benchmarks/bench_simulated_camera.py [--repeats 20]

Prints the median time of a grab on one core (OpenCV single-threaded) for the
ideal and the realistic camera, Mono8 and Mono12: with the sample unchanged
(the live view's case: the noise-free frame reused, the noise added) and with
the stage moving between grabs (the sample drawn again, the noise-free frame
computed again).  The camera's frame time is 111 ms (9 fps).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import cv2

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.profile import load_profile, with_ideal_cameras
from fibrobot_core.sim.rig import SimulatedRig


def median_ms(grab, repeats: int, between=None) -> float:
    grab()  # first frame: the caches filled
    times = []
    for i in range(repeats):
        if between is not None:
            between(i)
        t = time.perf_counter()
        grab()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    base = load_profile()
    profiles = {"ideal": with_ideal_cameras(base)}
    for fmt in ("Mono8", "Mono12"):
        profiles[f"realistic {fmt}"] = replace(base, cameras=tuple(
            replace(c, simulated=replace(c.simulated, pixel_format=fmt)) for c in base.cameras))
    print("camera | sample unchanged, median ms | stage moving, median ms")
    for name, profile in profiles.items():
        sim = SimulatedRig(profile=profile, clock=VirtualClock(), zoom=2.0, seed=0)
        try:
            cam = sim.cameras[0]
            still = median_ms(cam.grab, args.repeats)
            stage = sim.rig.axes["stage.x"]
            moving = median_ms(cam.grab, args.repeats,
                               between=lambda i, stage=stage: stage.move_to(10.0 * (i % 2 + 1)).wait())
            print(f"{name} | {still:.1f} | {moving:.1f}")
        finally:
            sim.close()


if __name__ == "__main__":
    main()
