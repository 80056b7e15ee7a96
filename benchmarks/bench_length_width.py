"""Length and width of generated fibers against their ground truth, at every
orientation and on curved fibers (issue 15, Deliver 4).

    python benchmarks/bench_length_width.py [--angles 24] [--scenes 6]

Straight fibers 600-1800 µm long and 14-45 µm wide are drawn at orientations
0-180° (sub-pixel positions drawn at random), and curly fibers (70 and
150 °/mm) in generated scenes, on 8-bit frames at 2.24 µm/px (the 2X zoom)
with the simulator's default rendering (optics blur σ 1 px, noise σ 2.5
grey, background 6-14 grey).  The truth is the fiber as the simulator draws
it (:class:`fibrobot_core.sim.render.FiberTruth`): length from tip to tip,
the rounded ends included (``tip_to_tip_px``: the centerline's length plus
how far the drawn mask reaches beyond each end), width the drawn band's
(``drawn_width_px``).  Each line gives the mean signed and the median
absolute relative error, for the measured length and width (method
'edges', the default) and for the count of skeleton steps with the
distance-transform width (method 'steps', SPEC 3.4 before issue 15).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.sim.render import RenderSettings, render_top_view
from fibrobot_core.sim.scene import FiberModel, FiberScene, random_fiber_scene
from fibrobot_core.vision.params import MeasureParams

UM_PER_PX = 2.24
METHODS = {"edges": VisionParams(), "steps": VisionParams(measure=MeasureParams(method="steps"))}


def straight_scene(rng: np.random.Generator, angle_deg: float, shape: tuple[int, int]) -> FiberScene:
    """One straight fiber through the frame's centre (sub-pixel offset) at ``angle_deg``."""
    length = rng.uniform(600.0, 1800.0)
    width = rng.uniform(14.0, 45.0)
    h, w = shape
    centre = np.array([w / 2, h / 2]) * UM_PER_PX + rng.uniform(-UM_PER_PX, UM_PER_PX, 2)
    a = np.radians(angle_deg)
    s = np.linspace(-length / 2, length / 2, int(length / 4.0) + 1)
    xy = centre + s[:, None] * np.array([np.cos(a), np.sin(a)])
    brightness = rng.uniform(60.0, 200.0) * np.ones(len(s))
    fiber = FiberModel(np.column_stack([xy, np.full(len(s), width / 2)]), float(width), brightness)
    return FiberScene(fibers=(fiber,), field_um=(w * UM_PER_PX, h * UM_PER_PX))


def matched(image: np.ndarray, truths, result) -> list[tuple]:
    """(truth, object) of each isolated fiber found whole: one fiber object
    covers more than half its drawn pixels; neither touches the frame's edge."""
    h, w = image.shape
    out = []
    for t in truths:
        v0, u0, v1, u1 = t.bbox
        if v0 == 0 or u0 == 0 or v1 == h or u1 == w:
            continue
        full = t.full_mask(image.shape)
        for o in result.objects:
            if o.object_class != "fiber" or o.touches_border:
                continue
            a0, b0, a1, b1 = o.bbox_px
            if np.count_nonzero(full[b0:b1 + 1, a0:a1 + 1] & o.mask) > 0.5 * np.count_nonzero(t.mask):
                out.append((t, o))
                break
    return out


def errors(pairs: list[tuple]) -> tuple[np.ndarray, np.ndarray]:
    length = np.array([(o.length_px - t.tip_to_tip_px) / t.tip_to_tip_px for t, o in pairs])
    width = np.array([(o.width_um / UM_PER_PX - t.drawn_width_px) / t.drawn_width_px for t, o in pairs])
    return length, width


def line(name: str, length: np.ndarray, width: np.ndarray) -> str:
    if len(length) == 0:
        return f"  {name:<22} (no fiber found)"
    return (f"  {name:<22} {len(length):4d}  length {100 * length.mean():+6.2f} % mean, "
            f"{100 * np.median(np.abs(length)):5.2f} % median |e|, {100 * np.abs(length).max():5.2f} % max;  "
            f"width {100 * width.mean():+6.2f} % mean, {100 * np.median(np.abs(width)):5.2f} % median |e|")


def orientations(n_angles: int, per_angle: int) -> None:
    shape = (900, 900)
    print(f"straight fibers, {n_angles} orientations 0-180°, {per_angle} fibers each "
          f"(600-1800 µm, 14-45 µm wide), {shape[1]}x{shape[0]} frames")
    by_method: dict[str, list] = {m: [] for m in METHODS}
    worst = {m: 0.0 for m in METHODS}
    for k in range(n_angles):
        angle = 180.0 * k / n_angles
        rng = np.random.default_rng(100 + k)
        pairs: dict[str, list] = {m: [] for m in METHODS}
        for i in range(per_angle):
            image, truths = render_top_view(straight_scene(rng, angle, shape), um_per_px=UM_PER_PX,
                                            image_shape=shape, seed=1000 * k + i)
            for m, params in METHODS.items():
                pairs[m] += matched(image, truths, analyze_image(image, um_per_px=UM_PER_PX, params=params))
        for m in METHODS:
            length, width = errors(pairs[m])
            by_method[m] += pairs[m]
            worst[m] = max(worst[m], abs(float(length.mean())) if len(length) else 1.0)
        length, width = errors(pairs["edges"])
        print(line(f"{angle:6.1f}° edges", length, width))
    for m in METHODS:
        print(line(f"all angles, {m}", *errors(by_method[m])))
        print(f"  {'':<22}       worst orientation's mean length error {100 * worst[m]:.2f} %")


def curved(n_scenes: int) -> None:
    shape = (1400, 1600)
    for curl in (70.0, 150.0):
        pairs: dict[str, list] = {m: [] for m in METHODS}
        for seed in range(n_scenes):
            scene = random_fiber_scene(500 + seed, n_fibers=8, field_um=(shape[1] * UM_PER_PX, shape[0] * UM_PER_PX),
                                       length_um=(600.0, 1800.0), curl_deg_per_mm=curl, min_gap_um=60.0)
            image, truths = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=shape, seed=seed)
            for m, params in METHODS.items():
                pairs[m] += matched(image, truths, analyze_image(image, um_per_px=UM_PER_PX, params=params))
        print(f"curly fibers, {curl:g} °/mm RMS turning, {n_scenes} scenes of 8")
        for m in METHODS:
            print(line(m, *errors(pairs[m])))


def conditions(n_scenes: int) -> None:
    """The same curly scenes under a blurrier, noisier or dimmer camera."""
    shape = (1400, 1600)
    for name, settings, gain in (("optics blur σ 2.5 px", RenderSettings(psf_sigma_px=2.5), 1.0),
                                 ("noise σ 6 grey", RenderSettings(noise_sigma=6.0), 1.0),
                                 ("exposure 40 %", RenderSettings(), 0.4)):
        pairs = []
        for seed in range(n_scenes):
            scene = random_fiber_scene(500 + seed, n_fibers=8, field_um=(shape[1] * UM_PER_PX, shape[0] * UM_PER_PX),
                                       length_um=(600.0, 1800.0), min_gap_um=60.0)
            image, truths = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=shape, seed=seed,
                                            settings=settings)
            if gain != 1.0:
                image = np.rint(image * gain).astype(np.uint8)
            pairs += matched(image, truths, analyze_image(image, um_per_px=UM_PER_PX))
        print(line(f"edges, {name}", *errors(pairs)))


def nominal(n_scenes: int) -> None:
    """How the drawn fibers differ from the scene's nominal sizes."""
    shape = (1400, 1600)
    dl, dw = [], []
    for seed in range(n_scenes):
        scene = random_fiber_scene(500 + seed, n_fibers=8, field_um=(shape[1] * UM_PER_PX, shape[0] * UM_PER_PX),
                                   length_um=(600.0, 1800.0), min_gap_um=60.0)
        _image, truths = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=shape, seed=seed)
        for t in truths:
            f = scene.fibers[t.index]
            nominal_len = (f.length_um + f.width_um) / UM_PER_PX
            dl.append((t.tip_to_tip_px - nominal_len) * UM_PER_PX)
            dw.append((t.drawn_width_px - f.width_um / UM_PER_PX) * UM_PER_PX)
    print(f"the simulator's drawing against the scene's nominal sizes ({len(dl)} fibers): tip to tip "
          f"{np.mean(dl):+.1f} µm mean over length_um + width_um, width {np.mean(dw):+.1f} µm mean over width_um")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", type=int, default=24)
    ap.add_argument("--per-angle", type=int, default=4)
    ap.add_argument("--scenes", type=int, default=6)
    args = ap.parse_args()
    t0 = time.perf_counter()
    orientations(args.angles, args.per_angle)
    curved(args.scenes)
    print(f"curly fibers (70 °/mm), {args.scenes} scenes of 8, other imaging")
    conditions(args.scenes)
    nominal(args.scenes)
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
