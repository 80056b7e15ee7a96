"""Wet-fiber scenes generated independently of the project's simulator.

The decisions' repeatability and the rules' measurement noise are measured
on frames that share no code with :mod:`fibrobot_core.sim` (issue 15: a
generator written to the analysis's taste would hide its weaknesses).  The
model here is deliberately different from the simulator's: each fiber is a
curve of smoothly varying curvature (a random walk of the bending, not arcs),
drawn on a 4x finer grid with round caps, given a rounded cross-section
(brightness ∝ sqrt of the depth under the fiber's surface) and a brightness
that drifts along its length, then area-averaged to the camera's pixels,
blurred and given shot-like noise.  Dust specks lie about.

Only numpy and OpenCV are used; everything is seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SUPERSAMPLE = 4


@dataclass(frozen=True)
class Fiber:
    """One fiber in scene µm: its centerline (N, 2) (x, y) and width."""

    centerline_um: np.ndarray
    width_um: float
    brightness: float  # grey level at the fiber's axis, 8-bit


@dataclass(frozen=True)
class Scene:
    fibers: list[Fiber]
    specks_um: np.ndarray  # (M, 3) x, y, radius
    field_um: tuple[float, float]


def _curve(rng: np.random.Generator, length_um: float, bend_deg_per_mm: float) -> np.ndarray:
    """A centerline of the given length, starting at the origin: the heading
    changes by a random walk of curvature (deg per mm), sampled every 2 µm."""
    n = max(3, int(length_um / 2.0))
    ds = length_um / (n - 1)
    curvature = np.cumsum(rng.normal(0.0, 1.0, n))  # a wandering bend
    curvature = curvature - curvature.mean()
    curvature *= bend_deg_per_mm / max(np.abs(curvature).max(), 1e-9) * rng.uniform(0.0, 1.0)
    curvature += rng.normal(0.0, bend_deg_per_mm / 3)  # and a steady one
    heading = rng.uniform(0, 2 * np.pi) + np.cumsum(np.radians(curvature) * ds / 1000.0)
    steps = np.column_stack([np.cos(heading), np.sin(heading)]) * ds
    pts = np.vstack([[0.0, 0.0], np.cumsum(steps[:-1], axis=0)])
    return pts - pts.mean(axis=0)


def random_scene(seed: int, *, n_fibers: int = 10, field_um: tuple[float, float] = (5400.0, 4500.0),
                 length_um: tuple[float, float] = (800.0, 3000.0), width_um: tuple[float, float] = (20.0, 45.0),
                 bend_deg_per_mm: float = 60.0, n_specks: int = 12, margin_um: float = 150.0,
                 within_disc: bool = False) -> Scene:
    """Fibers at random places (crossings allowed, as on a real slide), kept
    ``margin_um`` inside the field (``within_disc``: inside the disc the field
    inscribes, so that any turn about its centre keeps them in view), and dust
    specks 4-15 µm in radius."""
    rng = np.random.default_rng(seed)
    fibers = []
    while len(fibers) < n_fibers:
        pts = _curve(rng, rng.uniform(*length_um), bend_deg_per_mm)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.asarray(field_um) - 2 * margin_um - (hi - lo)
        if (span <= 0).any():
            continue
        pts = pts - lo + margin_um + rng.uniform(0, 1, 2) * span
        centre = np.asarray(field_um) / 2
        if within_disc and np.hypot(*(pts - centre).T).max() > min(field_um) / 2 - margin_um:
            continue
        fibers.append(Fiber(pts, float(rng.uniform(*width_um)), float(rng.uniform(70.0, 230.0))))
    specks = np.column_stack([rng.uniform(0, field_um[0], n_specks), rng.uniform(0, field_um[1], n_specks),
                              rng.uniform(4.0, 15.0, n_specks)])
    return Scene(fibers, specks, field_um)


def pixel_to_um(uv: np.ndarray, um_per_px: float) -> np.ndarray:
    """A pixel's centre (u, v) in scene µm (pixel u spans [u, u + 1) pixels)."""
    return (np.asarray(uv, dtype=float) + 0.5) * um_per_px


def turn_back(uv: np.ndarray, scene: Scene, angle_deg: float, um_per_px: float) -> np.ndarray:
    """Pixels of a frame of ``rotate_scene(scene, angle_deg)`` mapped back to the unturned frame's pixels."""
    xy = rotate_scene(Scene([Fiber(pixel_to_um(uv, um_per_px).reshape(-1, 2), 1.0, 1.0)], np.empty((0, 3)),
                            scene.field_um), -angle_deg).fibers[0].centerline_um
    return (xy / um_per_px - 0.5).reshape(np.shape(uv))


def rotate_scene(scene: Scene, angle_deg: float) -> Scene:
    """The scene turned about the field's centre (a rotary stage under a fixed camera)."""
    c = np.asarray(scene.field_um) / 2
    t = np.radians(angle_deg)
    r = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])

    def turn(xy):
        return (xy - c) @ r.T + c

    fibers = [Fiber(turn(f.centerline_um), f.width_um, f.brightness) for f in scene.fibers]
    specks = np.column_stack([turn(scene.specks_um[:, :2]), scene.specks_um[:, 2]])
    return Scene(fibers, specks, scene.field_um)


def render(scene: Scene, *, um_per_px: float, seed: int = 0, shift_px: tuple[float, float] = (0.0, 0.0),
           blur_px: float = 0.9, noise: float = 2.0, background: float = 8.0) -> np.ndarray:
    """The scene as an 8-bit backlit frame; ``shift_px`` moves the scene by a
    fraction of a pixel (the sampling changes, the scene does not)."""
    rng = np.random.default_rng(seed)
    w = int(round(scene.field_um[0] / um_per_px))
    h = int(round(scene.field_um[1] / um_per_px))
    k = SUPERSAMPLE
    fine = np.zeros((h * k, w * k), np.float32)
    scale = k / um_per_px
    offset = np.asarray(shift_px) * k
    for f in scene.fibers:
        pts = (f.centerline_um * scale + offset)
        thickness = max(1, int(round(f.width_um * scale)))
        pad = thickness + 4
        x0, y0 = np.maximum(np.floor(pts.min(axis=0)).astype(int) - pad, 0)
        x1, y1 = np.minimum(np.ceil(pts.max(axis=0)).astype(int) + pad, (fine.shape[1], fine.shape[0]))
        if x1 <= x0 or y1 <= y0:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        fixed = np.round((pts - (x0, y0)) * 16).astype(np.int32)  # 4 fractional bits
        cv2.polylines(mask, [fixed.reshape(-1, 1, 2)], False, 255, thickness, cv2.LINE_8, shift=4)
        depth = cv2.distanceTransform(mask, cv2.DIST_L2, 5) / (thickness / 2)
        profile = np.sqrt(np.clip(depth, 0.0, 1.0))
        # brightness drifts along the fiber (twist between the polarizers), never below half
        cols = np.arange(x0, x1, dtype=np.float32)
        drift = 0.75 + 0.25 * np.sin(cols / (300 * k) + f.brightness)
        crop = fine[y0:y1, x0:x1]
        np.maximum(crop, profile * f.brightness * drift[None, :], out=crop)
    for x, y, r in scene.specks_um:
        cv2.circle(fine, (int((x * scale + offset[0]) * 16), int((y * scale + offset[1]) * 16)),
                   max(16, int(r * scale * 16)), 120.0, -1, cv2.LINE_8, shift=4)
    frame = cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA)
    frame = cv2.GaussianBlur(frame, (0, 0), blur_px)
    frame += background
    frame += rng.normal(0.0, 1.0, frame.shape).astype(np.float32) * np.sqrt(noise ** 2 + 0.02 * frame)
    return np.clip(np.rint(frame), 0, 255).astype(np.uint8)
