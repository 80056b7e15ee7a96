"""Render a fiber scene as the polarized-backlight camera sees it.

Bright fibers on a dark, slightly uneven background, blurred by the optics'
point spread function, with sensor noise (SPEC 8 numbers as defaults).  Each
rendered fiber comes with its ground truth in the image: its mask (before
blur), centerline in pixels and width.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.sim.scene import FiberScene


@dataclass(frozen=True)
class RenderSettings:
    background: tuple[float, float] = (6.0, 14.0)  # grey levels, smooth gradient across the frame
    noise_sigma: float = 2.5  # grey levels, additive Gaussian
    psf_sigma_px: float = 1.0  # Gaussian blur of the optics
    dtype: str = "uint8"  # "uint8" or "uint16" (16-bit scales grey levels by 257)


DEFAULT_RENDER = RenderSettings()


@dataclass(frozen=True)
class FiberTruth:
    """Ground truth of one fiber in one image.

    ``mask`` is the fiber's pixels inside ``bbox`` = (v0, u0, v1, u1), end
    exclusive; ``centerline_px`` (N, 2) is (u, v); ``width_px`` is mask area
    over centerline length.
    """

    index: int
    bbox: tuple[int, int, int, int]
    mask: np.ndarray
    centerline_px: np.ndarray
    width_px: float
    length_px: float

    @property
    def drawn_width_px(self) -> float:
        """The width of the fiber as drawn: the mask's area is a band of this
        width along the centerline plus its two rounded ends (a disc of the
        same width), so area = w·L + π·w²/4.  OpenCV draws thick lines an odd
        number of pixels wide, so this is 1–2 px more than ``width_um`` says."""
        area = float(np.count_nonzero(self.mask))
        length = self.length_px
        return float((np.sqrt(length**2 + np.pi * area) - length) * 2.0 / np.pi)

    @property
    def tip_to_tip_px(self) -> float:
        """The fiber's physical length as drawn: the centerline's length plus
        how far the mask reaches beyond each end of it (the rounded ends, about
        half a width each), measured on the mask's pixels."""
        v, u = np.nonzero(self.mask)
        pixels = np.column_stack([u + self.bbox[1], v + self.bbox[0]]).astype(np.float64)
        line = self.centerline_px[:, :2]
        reach = self.drawn_width_px
        total = self.length_px
        for end, inner in ((line[0], line[1]), (line[-1], line[-2])):
            direction = end - inner
            direction = direction / max(float(np.hypot(*direction)), 1e-12)
            rel = pixels - end
            near = np.hypot(rel[:, 0], rel[:, 1]) <= reach
            if near.any():
                total += max(0.0, float((rel[near] @ direction).max()) + 0.5)  # the pixel's far edge
        return total

    def full_mask(self, shape: tuple[int, int]) -> np.ndarray:
        out = np.zeros(shape, dtype=bool)
        v0, u0, v1, u1 = self.bbox
        out[v0:v1, u0:u1] = self.mask
        return out


def top_view_px(points_um: np.ndarray, um_per_px: float, origin_px: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Orthographic top camera: (N, 3) µm -> (N, 2) pixel (u, v); u along x, v along y."""
    return points_um[:, :2] / um_per_px + np.asarray(origin_px, dtype=float)


def draw_fibers(
    scene: FiberScene,
    *,
    um_per_px: float,
    image_shape: tuple[int, int],
    origin_px: tuple[float, float] = (0.0, 0.0),
    project=None,
    segments_per_call: int = 1,
    dtype=np.float32,
    brightness_factor=None,
) -> tuple[np.ndarray, list[FiberTruth]]:
    """The scene's fibers as radiance (float32 grey levels, before blur and
    noise), and each fiber's ground truth in the image.

    ``project`` maps (N, 3) µm to (N, 2) pixels (default: the orthographic top
    view); ``um_per_px`` is the pixel size on the sample, for the widths.
    ``segments_per_call`` > 1 draws that many segments at a time with one
    brightness (live cameras: faster, the brightness a little coarser);
    ``dtype`` uint8 for them too (grey levels rounded).  ``brightness_factor(uv)``
    gives a factor per centerline point from its image position (a real camera's
    crossed polarizers: :func:`fibrobot_core.sim.sensor.polarizer_factor`);
    grey levels are capped at 255 either way.
    """
    h, w = image_shape
    radiance = np.zeros((h, w), dtype=dtype)
    truths: list[FiberTruth] = []
    shift = 4  # sub-pixel bits for cv2 drawing
    for index, fiber in enumerate(scene.fibers):
        if project is None:
            uv = top_view_px(fiber.centerline_um, um_per_px, origin_px)
        else:
            uv = project(fiber.centerline_um)
        brightness = fiber.brightness
        if brightness_factor is not None:
            brightness = np.minimum(brightness * brightness_factor(uv), 255.0)
        thickness = max(1, int(round(fiber.width_um / um_per_px)))
        pad = thickness + 2
        u0 = max(0, int(np.floor(uv[:, 0].min())) - pad)
        v0 = max(0, int(np.floor(uv[:, 1].min())) - pad)
        u1 = min(w, int(np.ceil(uv[:, 0].max())) + pad + 1)
        v1 = min(h, int(np.ceil(uv[:, 1].max())) + pad + 1)
        if u1 <= u0 or v1 <= v0:
            continue
        canvas = np.zeros((v1 - v0, u1 - u0), dtype=dtype)
        if segments_per_call > 1:
            fixed_a = np.round((uv - [u0, v0]) * (1 << shift)).astype(np.int32)
            k = segments_per_call
            for i in range(0, len(fixed_a) - 1, k):
                piece = fixed_a[i:i + k + 1]
                grey_i = float(np.mean(brightness[i:i + k + 1]))
                cv2.polylines(canvas, [piece.reshape(-1, 1, 2)], False, grey_i, thickness, cv2.LINE_8, shift)
        else:
            fixed = np.round((uv - [u0, v0]) * (1 << shift)).astype(np.int64).tolist()
            grey = (0.5 * (brightness[:-1] + brightness[1:])).tolist()
            for i in range(len(fixed) - 1):
                cv2.line(canvas, fixed[i], fixed[i + 1], grey[i], thickness, cv2.LINE_8, shift)
        mask = canvas > 0
        if not mask.any():
            continue
        np.maximum(radiance[v0:v1, u0:u1], canvas, out=radiance[v0:v1, u0:u1])
        length_px = float(np.sum(np.linalg.norm(np.diff(uv, axis=0), axis=1)))
        truths.append(
            FiberTruth(
                index=index,
                bbox=(v0, u0, v1, u1),
                mask=mask,
                centerline_px=uv,
                width_px=float(mask.sum() / max(length_px, 1.0)),
                length_px=length_px,
            )
        )
    draw_debris(radiance, scene, um_per_px=um_per_px, origin_px=origin_px, project=project)
    return radiance, truths


def debris_outline_um(particle, n: int = 24) -> np.ndarray:
    """(n, 3) points around a debris particle's ellipse, at its centre height."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    a, b = particle.axes_um[0] / 2, particle.axes_um[1] / 2
    h = np.radians(particle.heading_deg)
    x, y = a * np.cos(t), b * np.sin(t)
    cx, cy, cz = particle.centre_um
    return np.column_stack([cx + x * np.cos(h) - y * np.sin(h), cy + x * np.sin(h) + y * np.cos(h), np.full(n, cz)])


def draw_debris(radiance: np.ndarray, scene: FiberScene, *, um_per_px: float,
                origin_px: tuple[float, float] = (0.0, 0.0), project=None) -> None:
    """The scene's debris particles into ``radiance`` (in place; brighter wins)."""
    shift = 4
    h, w = radiance.shape
    for particle in scene.debris:
        pts = debris_outline_um(particle)
        uv = top_view_px(pts, um_per_px, origin_px) if project is None else project(pts)
        u0, v0 = max(0, int(np.floor(uv[:, 0].min())) - 1), max(0, int(np.floor(uv[:, 1].min())) - 1)
        u1, v1 = min(w, int(np.ceil(uv[:, 0].max())) + 2), min(h, int(np.ceil(uv[:, 1].max())) + 2)
        if u1 <= u0 or v1 <= v0:
            continue
        fixed = np.round((uv - [u0, v0]) * (1 << shift)).astype(np.int32).reshape(-1, 1, 2)
        canvas = np.zeros((v1 - v0, u1 - u0), dtype=radiance.dtype)
        cv2.fillPoly(canvas, [fixed], float(particle.brightness), cv2.LINE_8, shift)
        np.maximum(radiance[v0:v1, u0:u1], canvas, out=radiance[v0:v1, u0:u1])


def render_top_view(
    scene: FiberScene,
    *,
    um_per_px: float,
    image_shape: tuple[int, int] = (2056, 2452),
    origin_px: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    settings: RenderSettings = DEFAULT_RENDER,
) -> tuple[np.ndarray, list[FiberTruth]]:
    """Return the camera frame (``image_shape``, uint8 or uint16) and per-fiber truth."""
    radiance, truths = draw_fibers(scene, um_per_px=um_per_px, image_shape=image_shape, origin_px=origin_px)
    return finish_frame(radiance, image_shape=image_shape, seed=seed, settings=settings), truths


def finish_frame(radiance: np.ndarray, *, image_shape: tuple[int, int], seed: int,
                 settings: RenderSettings) -> np.ndarray:
    """Optics blur, background and sensor noise, quantisation."""
    h, w = image_shape
    if settings.psf_sigma_px > 0:
        radiance = cv2.GaussianBlur(radiance, (0, 0), settings.psf_sigma_px)
    rng = np.random.default_rng(seed)
    lo, hi = settings.background
    gradient = np.linspace(lo, hi, w, dtype=np.float32)[None, :] * np.ones((h, 1), dtype=np.float32)
    radiance += gradient
    radiance += rng.normal(0.0, settings.noise_sigma, size=(h, w)).astype(np.float32)
    if settings.dtype == "uint16":
        return np.clip(radiance * 257.0, 0, 65535).astype(np.uint16)
    return np.clip(np.rint(radiance), 0, 255).astype(np.uint8)
