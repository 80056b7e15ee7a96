"""Wet-fiber grasp decisions: repeatability over four orientations and the
time inspection adds to the analysis.

    python benchmarks/bench_wet_grasp.py [--scenes 10]

Generated scenes: 2452 x 2056 frames at 4.49 µm/px (1X zoom) with 20 planar
wet fibers 0.8-3 mm long (crossings allowed), each analysed as it is and
rotated by 90, 180 and 270 degrees (np.rot90); the chosen grasp points are
mapped back to the first orientation.  Real images: ../shared/data's fiber
images at an assumed 4.49 µm/px with the rules' lengths quartered (e_min 50 µm,
e_max 150, l_min 100, clearance 37.5), as their fibers are short.  Definitions in fibrobot_core.grasp.repeatability.

Independent scenes (``tests/independent_scenes.py``, no code shared with the
simulator; issue 15): 1200 x 1000 frames at 4.49 µm/px with 8 fibers, in the
four 90-degree rotations and re-rendered with the sample turned by 0, 37, 128
and 251 degrees about the frame's centre.  A borderline fiber is not
graspable (``allow_borderline`` false), so it counts as not chosen; the share
of borderline fibers among those that pass every rule is printed too.

Realistic camera (issue 15): the same generated scenes through the simulated
Fibrobot I camera of the built-in wet profile (``[cameras.simulated]``: uneven
backlight, vignetting, dust, noise, hot and dead pixels, fibers as bright as
their angle to the crossed polarizers), so that turning the stage changes a
fiber's brightness as well as its pixels.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import cv2
import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.grasp.params import WetGraspParams
from fibrobot_core.grasp.repeatability import Repeatability, repeatability, rot90_point_back
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.vision import SegmentationParams, SkeletonParams
from fibrobot_core.vision.frames import as_grey_frame, read_image

UM_PER_PX = 4.49
ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "fibers"
sys.path.insert(0, str(ROOT))
from tests import independent_scenes  # noqa: E402

INDEPENDENT_SHAPE = (1000, 1200)


def wet_scene(seed: int):
    return random_fiber_scene(seed, n_fibers=20, field_um=(2452 * UM_PER_PX, 2056 * UM_PER_PX),
                              length_um=(800.0, 3000.0), width_um=(20.0, 45.0), curl_deg_per_mm=40.0)


def wet_frame(seed: int) -> np.ndarray:
    image, _ = render_top_view(wet_scene(seed), um_per_px=UM_PER_PX, seed=seed)
    return image


class RealisticCamera:
    """Frames as the built-in wet profile's simulated camera renders them (its sensor model and the
    polarizers), for scenes already placed in the image (µm from the frame's corner)."""

    def __init__(self, shape=(2056, 2452), seed: int = 0):
        from fibrobot_core.hardware.profile import builtin_profile, load_profile
        from fibrobot_core.sim.sensor import SensorModel

        self.spec = load_profile(builtin_profile("wet")).cameras[0].simulated
        self.shape = shape
        self.sensor = SensorModel(self.spec, shape=shape, serial="SIM-TOP", seed=seed)

    def frame(self, scene) -> np.ndarray:
        from fibrobot_core.sim.render import DEFAULT_RENDER, draw_fibers
        from fibrobot_core.sim.sensor import polarizer_factor

        radiance, _ = draw_fibers(scene, um_per_px=UM_PER_PX, image_shape=self.shape, segments_per_call=8,
                                  dtype=np.uint8, brightness_factor=lambda uv: polarizer_factor(uv, self.spec))
        radiance = cv2.GaussianBlur(radiance, (0, 0), DEFAULT_RENDER.psf_sigma_px)
        return self.sensor.frame(radiance, level=1.0, exposure_scale=1.0, gain=1.0)


BORDERLINE = [0, 0]  # fibers that passed every rule, and how many of them were borderline


def count_borderline(result) -> None:
    for o in result.objects:
        g = o.wet_grasp
        if g is not None and (g.graspable or g.borderline):
            BORDERLINE[0] += 1
            BORDERLINE[1] += bool(g.borderline)


def orientations(image: np.ndarray, um_per_px: float, params: VisionParams | None) -> list[list[np.ndarray]]:
    out = []
    for k in range(4):
        rotated = np.ascontiguousarray(np.rot90(image, k))
        result = analyze_image(rotated, um_per_px=um_per_px, params=params)
        count_borderline(result)
        out.append([rot90_point_back(o.wet_grasp.grasp_points_px, k, rotated.shape)
                    for o in result.objects if o.wet_grasp.graspable])
    return out


def independent_scene(seed: int, within_disc: bool = False):
    h, w = INDEPENDENT_SHAPE
    return independent_scenes.random_scene(seed, n_fibers=8, field_um=(w * UM_PER_PX, h * UM_PER_PX),
                                           within_disc=within_disc)


def independent_orientations(n_scenes: int) -> Repeatability:
    total = Repeatability(0, 0, [])
    for seed in range(n_scenes):
        image = independent_scenes.render(independent_scene(5000 + seed), um_per_px=UM_PER_PX, seed=seed)
        total.add(repeatability(orientations(image, UM_PER_PX, None), um_per_px=UM_PER_PX))
    return total


def independent_stage_angles(n_scenes: int) -> Repeatability:
    total = Repeatability(0, 0, [])
    for seed in range(n_scenes):
        scene = independent_scene(7000 + seed, within_disc=True)
        choices = []
        for k, angle in enumerate((0.0, 37.0, 128.0, 251.0)):
            image = independent_scenes.render(independent_scenes.rotate_scene(scene, angle), um_per_px=UM_PER_PX,
                                              seed=10 * seed + k)
            result = analyze_image(image, um_per_px=UM_PER_PX)
            count_borderline(result)
            choices.append([independent_scenes.turn_back(o.wet_grasp.grasp_points_px, scene, angle, UM_PER_PX)
                            for o in result.objects if o.wet_grasp.graspable])
        total.add(repeatability(choices, um_per_px=UM_PER_PX))
    return total


def report(name: str, rep: Repeatability) -> None:
    if rep.n_chosen_any == 0:
        print(f"  {name:<44} chosen    0  (no fiber passes the rules)")
        return
    print(f"  {name:<44} chosen {rep.n_chosen_any:4d}  in all four {rep.n_chosen_all:4d}  "
          f"agreement {100 * rep.agreement:5.1f}%  spread {rep.mean_spread_um:5.1f} µm")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--no-real", action="store_true", help="leave out ../shared/data's images and the timing")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print("repeatability over four orientations (targets: agreement >= 98%, spread <= 20 µm)")
    total = Repeatability(0, 0, [])
    for seed in range(args.scenes):
        total.add(repeatability(orientations(wet_frame(100 + seed), UM_PER_PX, None), um_per_px=UM_PER_PX))
    report(f"generated wet scenes ({args.scenes} x 20 fibers)", total)
    report(f"rendered at stage angles 0/37/128/251 deg ({max(1, args.scenes // 2)} scenes)",
           stage_angles(max(1, args.scenes // 2)))
    print(f"  borderline: {BORDERLINE[1]} of {BORDERLINE[0]} fibers that pass every rule (target <= 10%)")
    BORDERLINE[:] = [0, 0]
    camera = RealisticCamera()
    real_cam = Repeatability(0, 0, [])
    for seed in range(args.scenes):
        real_cam.add(repeatability(orientations(camera.frame(wet_scene(100 + seed)), UM_PER_PX, None),
                                   um_per_px=UM_PER_PX))
    report(f"realistic camera, generated ({args.scenes} x 20 fibers)", real_cam)
    report(f"realistic camera, stage angles ({max(1, args.scenes // 2)} scenes)",
           stage_angles(max(1, args.scenes // 2), camera))
    print(f"  borderline: {BORDERLINE[1]} of {BORDERLINE[0]} fibers that pass every rule (target <= 10%)")
    BORDERLINE[:] = [0, 0]
    n_independent = 4 * args.scenes
    report(f"independent scenes ({n_independent} x 8 fibers)", independent_orientations(n_independent))
    report(f"independent, turned 0/37/128/251 deg ({n_independent // 2} scenes)",
           independent_stage_angles(n_independent // 2))
    print(f"  borderline: {BORDERLINE[1]} of {BORDERLINE[0]} fibers that pass every rule (target <= 10%)")
    if args.no_real:
        return
    if REAL.exists():
        # these images' fibers are 0.1-2 mm at this scale: the rules' lengths quartered
        real_params = VisionParams(
            segmentation=SegmentationParams(max_debris_diameter_px=20),
            skeleton=SkeletonParams(max_spur_um=40.0),
            grasp_wet=WetGraspParams(e_min_um=50.0, e_max_um=150.0, l_min_um=100.0, jaw_clearance_um=37.5,
                                     smoothing_um=5.0),
        )
        real_total = Repeatability(0, 0, [])
        for path in sorted(REAL.glob("*/*")):
            if path.suffix.lower() not in (".tif", ".png", ".jpg"):
                continue
            frame, _ = as_grey_frame(read_image(path))
            rep = repeatability(orientations(frame, UM_PER_PX, real_params), um_per_px=UM_PER_PX)
            real_total.add(rep)
            report(f"real: {path.name}", rep)
        report("real images, all", real_total)

    print("time inspection adds (one core, median of 15; target <= 20 ms; thesis 4.2 s with detection):")
    separate = random_fiber_scene(100, n_fibers=20, field_um=(2452 * UM_PER_PX, 2056 * UM_PER_PX),
                                  length_um=(800.0, 3000.0), width_um=(20.0, 45.0), curl_deg_per_mm=40.0,
                                  min_gap_um=160.0)
    frames = {"20 fibers, crossings allowed": wet_frame(100),
              "20 separate fibers (all inspected in full)": render_top_view(separate, um_per_px=UM_PER_PX,
                                                                            seed=1)[0]}
    for name, frame in frames.items():
        # the pipeline's own figure: the decisions, with debris particles as obstacles
        times = [analyze_image(frame, um_per_px=UM_PER_PX).timings_s["inspect"] for _ in range(15)]
        result = analyze_image(frame, um_per_px=UM_PER_PX)
        n_fibers = sum(o.object_class == "fiber" for o in result.objects)
        n_ok = sum(o.wet_grasp.graspable for o in result.objects)
        print(f"  2452 x 2056, {name:<42} {len(result.objects):3d} objects, {n_fibers:3d} fibers, "
              f"{n_ok:3d} graspable: {1000 * statistics.median(times):5.1f} ms")



def stage_angles(n_scenes: int, camera: RealisticCamera | None = None) -> Repeatability:
    """The same sample rendered at four rotary-stage angles (not multiples of
    90 degrees, so the pixels differ), the grasp points mapped back to the
    sample's frame through the (here exactly known) rotary axis."""
    from fibrobot_core.sim.stage import inverse_stage_transform, scene_on_stage

    angles = (0.0, 37.0, 128.0, 251.0)
    shape = (2056, 2452)
    field = (shape[1] * UM_PER_PX, shape[0] * UM_PER_PX)
    axis = (field[0] / 2, field[1] / 2)
    total = Repeatability(0, 0, [])
    for seed in range(n_scenes):
        # fibers within a disc around the axis, so every rotation keeps them in view
        scene = random_fiber_scene(200 + seed, n_fibers=14, field_um=(5200.0, 5200.0), length_um=(800.0, 2400.0),
                                   width_um=(20.0, 45.0), curl_deg_per_mm=40.0, min_gap_um=150.0)
        offset = (axis[0] - 2600.0, axis[1] - 2600.0)
        scene = scene_on_stage(scene, angle_deg=0.0, xy_um=offset)
        choices = []
        for k, angle in enumerate(angles):
            view = scene_on_stage(scene, angle_deg=angle, axis_um=axis)
            if camera is None:
                image, _ = render_top_view(view, um_per_px=UM_PER_PX, image_shape=shape, seed=1000 * seed + k)
            else:
                image = camera.frame(view)
            result = analyze_image(image, um_per_px=UM_PER_PX, significant_bits=None if camera is None
                                   else camera.spec.significant_bits)
            count_borderline(result)
            pairs = []
            for o in result.objects:
                if o.wet_grasp.graspable:
                    back = inverse_stage_transform(o.wet_grasp.grasp_points_px * UM_PER_PX, angle_deg=angle,
                                                   axis_um=axis)
                    pairs.append(back / UM_PER_PX)
            choices.append(pairs)
        total.add(repeatability(choices, um_per_px=UM_PER_PX))
    return total


if __name__ == "__main__":
    main()
