"""The first Detect after a start on a cold compile cache (issue 18): the application prepares the
analysis at opening (``warm_up_kernels``), so the first Detect is as fast as the next.

    python benchmarks/bench_first_detect.py

In a fresh process whose numba cache is an empty folder (a fresh install): the kernels' warm-up as
the application's opening runs it, then the simulated rig opened from a calibration made
beforehand (in another process, so its compilation is not counted here), then Detect twice; each
with its wall time and the seconds spent compiling kernels inside it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def child(data: str) -> None:
    from fibrobot_core.automation.control import compile_s
    from fibrobot_core.automation.warmup import warm_up_kernels
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station

    warm = warm_up_kernels()
    print(f"warm-up at opening (\"preparing the analysis\"): {warm.seconds:.1f} s, {warm.compiled} kernels compiled")
    st = Station("dry-fiber", data=DataDir(Path(data)))
    try:
        for k in (1, 2):
            images = st.grab()
            c0, t0 = compile_s(), time.perf_counter()
            d = st.detect(images)
            print(f"Detect {k}: {time.perf_counter() - t0:.2f} s wall, {compile_s() - c0:.2f} s of it compiling; "
                  f"{d.objects} objects, {len(d.candidates)} graspable")
    finally:
        st.close()


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--child":
        child(sys.argv[2])
        return
    from fibrobot_core.station.data_dir import DataDir
    from fibrobot_core.station.station import Station
    from fibrobot_gui.app import quick_calibration

    with tempfile.TemporaryDirectory() as data, tempfile.TemporaryDirectory() as cache:
        Station("dry-fiber", calibration_settings=quick_calibration(), data=DataDir(Path(data))).close()
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)  # nothing compiled yet: a fresh install
        subprocess.run([sys.executable, __file__, "--child", data], env=env, check=True)


if __name__ == "__main__":
    main()
