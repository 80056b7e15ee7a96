"""Frames under a real camera's imaging conditions, for the tests and the
imaging-conditions benchmark (issue 15): the generated scene's radiance
(:func:`fibrobot_core.sim.render.draw_fibers`) finished as a degraded camera
would give it.

Each condition starts from the clean rendering's settings (background 6-14
grey across the frame, noise sigma 2.5 grey, optics blur sigma 1 px) and
changes one thing:

- clean: nothing;
- uneven backlight: the background rises by 30 grey across the frame, and
  the light (fibers and background) falls to 60 % in the corners
  (vignetting, quadratic in the distance from the centre);
- noise and hot pixels: noise sigma 6 grey, 0.1 % of the pixels hot
  (uniform 80-255 grey);
- defocus: optics blur sigma 2.5 px;
- under-exposure: every grey level (fibers, background) at 40 %;
- jpeg 60: the 8-bit frame saved as JPEG at quality 60 and read back;
- 12-bit in 16: the frame as 12-bit data (grey x 4095/255) in 16-bit
  pixels, aligned low (Mono12);
- 12-bit aligned high: the same, shifted up by 4 bits (values multiples of 16).

What a condition does comes from its own quantities, never from the
analysis's rules.
"""

from __future__ import annotations

import cv2
import numpy as np

from fibrobot_core.sim.render import DEFAULT_RENDER

CONDITIONS = (
    "clean", "uneven backlight", "noise and hot pixels", "defocus", "under-exposure", "jpeg 60",
    "12-bit in 16", "12-bit aligned high",
)
BACKLIGHT_RISE_GREY = 30.0
VIGNETTING_CORNER = 0.6
NOISE_SIGMA_GREY = 6.0
HOT_PIXEL_SHARE = 0.001
HOT_PIXEL_GREY = (80.0, 255.0)
DEFOCUS_SIGMA_PX = 2.5
EXPOSURE = 0.4
JPEG_QUALITY = 60


def vignetting(shape: tuple[int, int], corner: float = VIGNETTING_CORNER) -> np.ndarray:
    """Relative illumination (float32): 1 in the centre, ``corner`` in the
    corners, quadratic in the distance from the centre."""
    h, w = shape
    v = (np.arange(h, dtype=np.float32) - (h - 1) / 2) / ((h - 1) / 2)
    u = (np.arange(w, dtype=np.float32) - (w - 1) / 2) / ((w - 1) / 2)
    r2 = (v[:, None] ** 2 + u[None, :] ** 2) / 2.0
    return (1.0 - (1.0 - corner) * r2).astype(np.float32)


def condition_frame(radiance: np.ndarray, condition: str, seed: int) -> np.ndarray:
    """The camera frame of ``radiance`` (float32 grey levels before blur,
    background and noise) under ``condition`` (one of :data:`CONDITIONS`)."""
    if condition not in CONDITIONS:
        raise ValueError(f"unknown imaging condition {condition!r}; one of {', '.join(CONDITIONS)}")
    h, w = radiance.shape
    rng = np.random.default_rng(seed)
    psf = DEFOCUS_SIGMA_PX if condition == "defocus" else DEFAULT_RENDER.psf_sigma_px
    light = cv2.GaussianBlur(radiance, (0, 0), psf)
    lo, hi = DEFAULT_RENDER.background
    light += np.linspace(lo, hi, w, dtype=np.float32)[None, :]
    noise = DEFAULT_RENDER.noise_sigma
    if condition == "uneven backlight":
        light += np.linspace(0.0, BACKLIGHT_RISE_GREY, w, dtype=np.float32)[None, :]
        light *= vignetting((h, w))
    elif condition == "under-exposure":
        light *= EXPOSURE
    elif condition == "noise and hot pixels":
        noise = NOISE_SIGMA_GREY
    light += rng.normal(0.0, noise, size=(h, w)).astype(np.float32)
    if condition == "noise and hot pixels":
        n_hot = int(round(HOT_PIXEL_SHARE * h * w))
        where = rng.choice(h * w, size=n_hot, replace=False)
        light.reshape(-1)[where] = rng.uniform(*HOT_PIXEL_GREY, size=n_hot)
    if condition in ("12-bit in 16", "12-bit aligned high"):
        frame = np.clip(np.rint(light * (4095.0 / 255.0)), 0, 4095).astype(np.uint16)
        return frame << 4 if condition == "12-bit aligned high" else frame
    frame = np.clip(np.rint(light), 0, 255).astype(np.uint8)
    if condition == "jpeg 60":
        ok, data = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        frame = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
    return frame
