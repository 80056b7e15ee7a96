"""Inputs from elsewhere stay within bounds: how long the refusals and the large inputs take.

    python benchmarks/bench_bounded_inputs.py

Prints the time to refuse a 2.7 MB tiled TIFF declaring 50000 x 50000 px (its
header is read, nothing decoded), and the time to read and match a 200,000-row
operator CSV against the sample image's objects (``fibrobot evaluate``'s work
less the analysis).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.analysis import analyze_image  # noqa: E402
from fibrobot_core.errors import BadInputError  # noqa: E402
from fibrobot_core.grasp.evaluation import compare_with_operator, read_operator_csv  # noqa: E402
from fibrobot_core.vision.frames import read_image  # noqa: E402
from tests.vision.test_image_limits import huge_tiled_tiff  # noqa: E402

UM = 4.49


def best_of(n, fn):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tif = Path(tmp) / "huge.tif"
        huge_tiled_tiff(tif)

        def refuse():
            try:
                read_image(tif)
            except BadInputError:
                return
            raise AssertionError("the huge TIFF was read")

        print(f"tiled TIFF {tif.stat().st_size / 1e6:.1f} MB declaring 50000 x 50000 px: refused in "
              f"{1000 * best_of(5, refuse):.0f} ms (best of 5)")

        sample = analyze_image(read_image(ROOT / "resources" / "sample_fibers.png"), um_per_px=UM)
        rng = np.random.default_rng(0)
        rows = []
        for k in range(200_000):
            o = sample.objects[k % len(sample.objects)]
            u0, v0, u1, v1 = o.bbox_px
            p = rng.uniform([u0, v0, u0, v0], [u1, v1, u1, v1])
            rows.append(f"sample_fibers.png,{p[0]:.2f},{p[1]:.2f},{p[2]:.2f},{p[3]:.2f}\n")
        csv_path = Path(tmp) / "operator.csv"
        csv_path.write_text("image,u1,v1,u2,v2\n" + "".join(rows), encoding="utf-8")
        t0 = time.perf_counter()
        truth = read_operator_csv(csv_path)
        t1 = time.perf_counter()
        agreement = compare_with_operator(sample.objects, truth["sample_fibers.png"], um_per_px=UM)
        t2 = time.perf_counter()
        print(f"operator CSV of 200,000 rows ({csv_path.stat().st_size / 1e6:.1f} MB), {len(sample.objects)} objects: "
              f"read {t1 - t0:.2f} s, matched {t2 - t1:.2f} s (TP {agreement.tp}, FN {agreement.fn})")


if __name__ == "__main__":
    main()
