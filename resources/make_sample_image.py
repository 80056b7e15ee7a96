"""Regenerate ``resources/sample_fibers.png``: a generated polarized-backlight
frame (1228 x 1028 px at 4.49 µm/px, 1X zoom) with seven separate fibers
that can be grasped, one too short, one cut by the image border, and one pair
bonded where they cross.

    python resources/make_sample_image.py
"""

from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import FiberModel, FiberScene, random_fiber_scene

UM_PER_PX = 4.49
SHAPE = (1028, 1228)


def straight_fiber(start_um, end_um, width_um: float, grey: float) -> FiberModel:
    xy = np.linspace(start_um, end_um, 200)
    return FiberModel(np.column_stack([xy, np.full(len(xy), width_um / 2)]), width_um, np.full(len(xy), grey))


def crossing_pair(centre_um: np.ndarray, angle_deg: float) -> tuple[FiberModel, FiberModel]:
    """Two straight fibers crossing at ``centre_um`` at ``angle_deg``."""
    fibers = []
    for heading, width, (lo, hi) in ((20.0, 36.0, (90, 170)), (20.0 + angle_deg, 30.0, (70, 120))):
        direction = np.array([np.cos(np.deg2rad(heading)), np.sin(np.deg2rad(heading))])
        s = np.linspace(-800.0, 800.0, 401)
        xy = centre_um + s[:, None] * direction
        brightness = lo + (hi - lo) * (s - s[0]) / (s[-1] - s[0])
        fibers.append(FiberModel(np.column_stack([xy, np.full(len(s), width / 2)]), width, brightness))
    return fibers[0], fibers[1]


if __name__ == "__main__":
    field = (SHAPE[1] * UM_PER_PX, SHAPE[0] * UM_PER_PX)
    separate = random_fiber_scene(
        7, n_fibers=7, field_um=(field[0] * 0.62, field[1]), length_um=(900.0, 2600.0),
        width_um=(20.0, 45.0), curl_deg_per_mm=40.0, min_gap_um=200.0,
    )
    pair = crossing_pair(np.array([field[0] * 0.81, field[1] * 0.5]), 70.0)
    short = straight_fiber((field[0] * 0.74, field[1] * 0.92), (field[0] * 0.82, field[1] * 0.88), 28.0, 120.0)
    cut = straight_fiber((field[0] * 0.80, field[1] * 0.10), (field[0] * 1.05, field[1] * 0.16), 32.0, 150.0)
    scene = FiberScene(fibers=separate.fibers + pair + (short, cut), field_um=field)
    image, _truth = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=SHAPE, seed=7)
    out = Path(__file__).with_name("sample_fibers.png")
    cv2.imwrite(str(out), image)
    print(f"wrote {out}")
