"""Batch analysis of an archive: `fibrobot analyze` over many full frames,
serial and with --jobs N processes (issue 15, Deliver 10).

    python benchmarks/bench_batch.py [--frames 100] [--jobs 2] [--folder DIR]

Writes ``--frames`` generated 2452 x 2056 8-bit PNG frames (20 curly fibers
each, 2.24 µm/px, as bench_vision's) to a folder (kept with ``--folder``,
reused when it already holds them), then times a fresh ``fibrobot analyze
FRAMES --json OUT`` process with --jobs 1 and with --jobs N, alternately,
``--rounds`` times each (the best of each counts: other work on a shared
machine only ever slows a run), checks that the JSON files are identical,
and prints frames per second, the speed-up and the machine's load average
(1 minute) before and after each run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import random_fiber_scene

UM_PER_PX = 2.24
SHAPE = (2056, 2452)


def make_frames(folder: Path, n: int) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        path = folder / f"frame{k:04d}.png"
        if not path.exists():
            scene = random_fiber_scene(3000 + k, n_fibers=20, length_um=(600.0, 1800.0), width_um=(13.5, 45.0))
            image, _ = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=SHAPE, seed=k)
            cv2.imwrite(str(path), image)
        paths.append(path)
    return paths


def timed_run(paths: list[Path], jobs: int, out: Path) -> tuple[float, tuple[float, float]]:
    cmd = [sys.executable, "-m", "fibrobot_core.cli", "analyze", *map(str, paths), "--um-per-px", str(UM_PER_PX),
           "--json", str(out), "--jobs", str(jobs)]
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0, (load_before, os.getloadavg()[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--folder", help="keep the frames here (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.folder) if args.folder else Path(tmp) / "frames"
        paths = make_frames(folder, args.frames)
        # warm the compiled kernels' cache and the files' pages
        subprocess.run([sys.executable, "-m", "fibrobot_core.cli", "analyze", str(paths[0]), "--um-per-px",
                        str(UM_PER_PX), "--json", str(Path(tmp) / "warm.json")], check=True, capture_output=True)
        print(f"{len(paths)} frames {SHAPE[1]} x {SHAPE[0]} uint8 PNG, {os.cpu_count()} cores")
        rates = {1: 0.0, args.jobs: 0.0}
        outputs = {}
        for _round in range(args.rounds):
            for jobs in (1, args.jobs):
                out = Path(tmp) / f"jobs{jobs}.json"
                wall, (before, after) = timed_run(paths, jobs, out)
                rates[jobs] = max(rates[jobs], len(paths) / wall)
                outputs[jobs] = out.read_bytes()
                print(f"  --jobs {jobs}: {wall:7.1f} s, {len(paths) / wall:5.2f} frames/s  "
                      f"(load average {before:.1f} before, {after:.1f} after)")
        print(f"  best: --jobs 1 {rates[1]:.2f} frames/s, --jobs {args.jobs} {rates[args.jobs]:.2f} frames/s")
        same = "identical" if outputs[1] == outputs[args.jobs] else "DIFFERENT"
        print(f"  speed-up {rates[args.jobs] / rates[1]:.2f}x with --jobs {args.jobs}; JSON {same} to the serial run's")


if __name__ == "__main__":
    main()
