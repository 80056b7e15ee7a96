"""Speed of the 2D vision pipeline on a generated full camera frame.

    python benchmarks/bench_vision.py [--repeats 15]

Prints the median time of each stage and of the whole analysis on one core
(OpenCV and numba single-threaded), the exact Guo-Hall implementations that
are installed, timed on the same mask with an identity check, and the wall
time and peak memory of a fresh ``fibrobot analyze`` process on the frame.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.vision import thin
from fibrobot_core.vision.pruning import prune_padded_inplace
from fibrobot_core.vision.segmentation import _objects_at, segment, skeleton_of, smooth
from fibrobot_core.vision.skeleton import describe_skeleton

UM_PER_PX = 2.24  # 2X zoom
SHAPE = (2056, 2452)
SEED = 2026


def benchmark_frame() -> np.ndarray:
    """About 20 curly fibers 6-20 px wide on a 2452 x 2056 8-bit frame."""
    scene = random_fiber_scene(SEED, n_fibers=20, length_um=(600.0, 1800.0), width_um=(13.5, 45.0))
    image, _truth = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=SHAPE, seed=SEED)
    return image


def median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def stage_times(frame: np.ndarray, repeats: int) -> dict[str, float]:
    params = VisionParams()
    seg = params.segmentation
    max_spur_px = int(round(params.skeleton.max_spur_um / UM_PER_PX))
    radius_px = int(np.ceil(params.skeleton.max_fiber_width_um / UM_PER_PX / 2))
    smoothed = smooth(frame, seg.denoise_px)
    objects = segment(frame, seg, max_spur_px, radius_px)

    def thin_all():
        for o in objects:
            skeleton_of(o.mask, 0)

    skeletons = [skeleton_of(o.mask, 0) for o in objects]

    def prune_all():
        for s in skeletons:
            prune_padded_inplace(s.copy(), max_spur_px)

    pruned = [skeleton_of(o.mask, max_spur_px) for o in objects]

    def describe_all():
        for s, o in zip(pruned, objects):
            describe_skeleton(s, o.mask, um_per_px=UM_PER_PX, params=params.skeleton)

    out = {
        "smooth (3x3 mean)": median_ms(lambda: smooth(frame, seg.denoise_px), repeats),
        "objects at T_low (label, debris)": median_ms(lambda: _objects_at(smoothed, seg.t_low, seg), repeats),
        "segment total (incl. per-object thresholds)": median_ms(
            lambda: segment(frame, seg, max_spur_px, radius_px), repeats
        ),
        "thin (final masks)": median_ms(thin_all, repeats),
        "prune": median_ms(prune_all, repeats),
        "describe (points, path, width, class)": median_ms(describe_all, repeats),
    }
    timings = [analyze_image(frame, um_per_px=UM_PER_PX).timings_s for _ in range(repeats)]
    out["measure (sub-pixel centerline and edges)"] = 1000 * statistics.median(t["measure"] for t in timings)
    out["WHOLE ANALYSIS (analyze_image)"] = 1000 * statistics.median(t["total"] for t in timings)
    return out


def thinning_comparison(mask: np.ndarray, repeats: int) -> list[tuple[str, float | None, str]]:
    ours = thin(mask)
    rows = [("fibrobot_core.vision.thin", median_ms(lambda: thin(mask), repeats), "reference of identity below")]
    try:
        from skimage.morphology import thin as sk_thin

        t0 = time.perf_counter()
        ref = sk_thin(mask)
        t = 1000 * (time.perf_counter() - t0)
        rows.append(("skimage.morphology.thin", t, "identical" if np.array_equal(ref, ours) else "DIFFERENT"))
    except ImportError:
        rows.append(("skimage.morphology.thin", None, "not installed"))
    try:
        from centrosome.cpmorphology import thin as cp_thin

        res = cp_thin(mask, iterations=10000)
        t = median_ms(lambda: cp_thin(mask, iterations=10000), max(3, repeats // 3))
        rows.append(("centrosome thin(iterations=10000)", t, "identical" if np.array_equal(res, ours) else "DIFFERENT"))
    except ImportError:
        rows.append(("centrosome thin(iterations=10000)", None, "not installed (pip install centrosome)"))
    if hasattr(cv2, "ximgproc"):
        m8 = mask.astype(np.uint8) * 255
        res = cv2.ximgproc.thinning(m8, thinningType=cv2.ximgproc.THINNING_GUOHALL) > 0
        t = median_ms(lambda: cv2.ximgproc.thinning(m8, thinningType=cv2.ximgproc.THINNING_GUOHALL), 3)
        rows.append(("cv2.ximgproc.thinning GUOHALL", t, "identical" if np.array_equal(res, ours) else "DIFFERENT"))
    else:
        rows.append(("cv2.ximgproc.thinning GUOHALL", None, "opencv-contrib not installed"))
    return rows


def fresh_process(frame: np.ndarray) -> dict[str, float]:
    """Wall time and peak RSS of `fibrobot analyze` on the frame (warm caches)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "frame.png"
        cv2.imwrite(str(path), frame)
        cli = ["analyze", str(path), "--um-per-px", str(UM_PER_PX), "--json", str(Path(tmp) / "r.json")]
        cmd = [sys.executable, "-m", "fibrobot_core.cli", *cli]
        subprocess.run(cmd, check=True, capture_output=True)  # warm the compile cache
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
        rss = statistics.median(_peak_rss_mib(f"import sys, runpy; sys.argv = ['fibrobot', *{cli!r}]; "
                                               "runpy.run_module('fibrobot_core.cli', run_name='__main__')")
                                for _ in range(3))
        imports = ("import fibrobot_core.cli, fibrobot_core.vision, fibrobot_core.vision.frames, "
                   "fibrobot_core.analysis.overlay, fibrobot_core.analysis.image, PIL.Image, PIL.PngImagePlugin")
        base_imports = _peak_rss_mib(imports)
        # the same process once its compiled kernels are loaded, by analysing
        # a small frame: everything above this is what the big frame costs
        warm = imports + ("; from fibrobot_core.sim.render import render_top_view; "
                          "from fibrobot_core.sim.scene import random_fiber_scene; "
                          "img, _ = render_top_view(random_fiber_scene(1, n_fibers=2, field_um=(400.0, 400.0), "
                          "length_um=(200.0, 300.0)), um_per_px=2.0, image_shape=(200, 200)); "
                          "fibrobot_core.analysis.image.analyze_image(img, um_per_px=2.0)")
        base_warm = _peak_rss_mib(warm)
        base_bare = _peak_rss_mib("pass")
    return {"wall_s": statistics.median(walls), "peak_rss_mib": rss, "rss_warm_mib": base_warm,
            "rss_imports_mib": base_imports, "rss_bare_mib": base_bare}


_HWM = """
import atexit, sys
def _report():
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmHWM'):
                sys.__stderr__.write('VMHWM_KB ' + line.split()[1] + '\\n')
atexit.register(_report)
"""


def _peak_rss_mib(code: str) -> float:
    """Peak RSS (VmHWM, which exec resets, unlike getrusage) of a fresh
    interpreter running ``code``."""
    proc = subprocess.run([sys.executable, "-c", _HWM + code], capture_output=True, text=True)
    for line in proc.stderr.splitlines():
        if line.startswith("VMHWM_KB "):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no memory figure from the child: {proc.stderr[-500:]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--skip-process", action="store_true", help="skip the fresh-process measurement")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    frame = benchmark_frame()
    analyze_image(frame, um_per_px=UM_PER_PX)  # compile / load the kernels
    result = analyze_image(frame, um_per_px=UM_PER_PX)
    n = len(result.objects)
    print(f"frame {frame.shape[1]} x {frame.shape[0]} uint8, {n} objects, one core, median of {args.repeats}")
    for name, ms in stage_times(frame, args.repeats).items():
        print(f"  {name:<46} {ms:8.1f} ms")
    mask = smooth(frame, 3) >= 30
    print(f"Guo-Hall thinning of the frame's T=30 mask ({int(mask.sum())} foreground px):")
    for name, ms, note in thinning_comparison(mask, args.repeats):
        t = f"{ms:8.1f} ms" if ms is not None else "       -   "
        print(f"  {name:<46} {t}  {note}")
    if not args.skip_process:
        p = fresh_process(frame)
        frame_mib = frame.nbytes / 2**20
        print("fresh process `fibrobot analyze FRAME.png --json OUT` (compile cache warm):")
        print(f"  wall time                                      {p['wall_s']:8.2f} s")
        print(f"  peak RSS                                       {p['peak_rss_mib']:8.1f} MiB")
        above = p["peak_rss_mib"] - p["rss_warm_mib"]
        print(f"  above the warm baseline ({p['rss_warm_mib']:.0f} MiB: imports + loaded kernels, small frame)"
              f"  {above:6.1f} MiB = {above / frame_mib:.1f} x the frame ({frame_mib:.1f} MiB)")
        print(f"  above interpreter + imports ({p['rss_imports_mib']:.0f} MiB)           "
              f"{p['peak_rss_mib'] - p['rss_imports_mib']:8.1f} MiB")
        print(f"  above bare interpreter ({p['rss_bare_mib']:.0f} MiB)                "
              f"{p['peak_rss_mib'] - p['rss_bare_mib']:8.1f} MiB")


if __name__ == "__main__":
    main()
