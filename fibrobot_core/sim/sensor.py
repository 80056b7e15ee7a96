"""A real camera behind crossed polarizers, as the simulated cameras render it.

The light a pixel receives, on the 8-bit grey scale at the nominal exposure::

    mean = black + k * (V * (level * b + s)) + k_dark * hot

``V`` is the illumination reaching the sensor: the backlight's gradient
across the frame times the optics' vignetting times the dust shadows on the
sensor window.  ``b`` is the light leaking through the crossed polarizers
where there is no sample (it grows towards the corners: oblique rays are
extinguished worse), ``level`` the backlight's intensity, ``s`` the sample's
light (the fibers, whose brightness the renderer already scaled by their
angle to the polarizers: :func:`polarizer_factor`; the jaw markers under the
calibration light).  ``k`` is the exposure and gain relative to nominal;
hot pixels' dark current grows with the exposure; dead pixels do not respond
to light (the black level and read noise only).  Shot
noise (``sqrt`` of the electrons, ``full_well_e`` at full scale) and read
noise are added per frame, then the frame is quantised to the pixel format
(Mono8: uint8; Mono12: 0..4095 in a uint16, aligned low as GenICam's
unpacked Mono12 is; Mono16: uint16).

The fixed pattern (gradient, vignetting, dust, hot and dead pixels) is the
camera's own: drawn from its serial number, the same at every opening.  Speed:
the unit noise is drawn once as a few int8 frames and cycled (as the ideal
camera cycles its noise frames); while the sample, light and exposure stay,
the frame made with each noise frame is kept and handed out again, so the
live view's frames cost a copy; a change costs the noise-free frame (four
passes over the pixels) and then one pass per new frame (docs/benchmarks.md).
"""

from __future__ import annotations

import hashlib

import cv2
import numpy as np

from fibrobot_core.hardware.profile_specs import SimulatedCameraSpec

NOISE_SCALE = 16.0  # the int8 noise frames hold unit normal noise times this (clipped at +-7.9 sigma)
HOT_GREY = (20.0, 255.0)  # hot pixels' dark signal at the nominal exposure (8-bit grey), log-uniform
DUST_DEPTH = (0.10, 0.35)  # share of the light a dust shadow takes at its centre
DUST_RADIUS_PX = (15.0, 60.0)


def serial_seed(serial: str) -> int:
    """A camera's fixed-pattern seed: from its serial number, stable across runs."""
    return int.from_bytes(hashlib.blake2b(serial.encode(), digest_size=8).digest(), "little")


def polarizer_factor(uv: np.ndarray, spec: SimulatedCameraSpec) -> np.ndarray:
    """(N,) brightness factor along a fiber's image centerline ``uv`` (N, 2):
    ``floor + (1 - floor) sin^2 2(phi - polarizer)``, with phi the local
    direction in the image, divided by its mean over all directions
    (``floor + (1 - floor) / 2``), so that a scene's grey levels are a fiber's
    brightness averaged over orientations: one at 45 degrees to the polarizers
    is 1.6x as bright, one along an axis 0.4x (floor 0.25)."""
    if len(uv) < 2:
        return np.ones(len(uv))
    d = np.gradient(np.asarray(uv, dtype=np.float64), axis=0)
    phi = np.arctan2(d[:, 1], d[:, 0]) - np.radians(spec.polarizer_deg)
    floor = spec.polarizer_floor
    return (floor + (1.0 - floor) * np.sin(2.0 * phi) ** 2) / (floor + (1.0 - floor) / 2.0)


class SensorModel:
    """The fixed pattern and noise of one simulated camera (``spec``, frames of ``shape``)."""

    def __init__(self, spec: SimulatedCameraSpec, *, shape: tuple[int, int], serial: str, seed: int = 0,
                 n_noise_frames: int = 4):
        self.spec = spec
        self.shape = shape
        self.full_scale = float(2 ** spec.significant_bits - 1)
        self.dtype = np.uint8 if spec.significant_bits == 8 else np.uint16
        self._cv_depth = cv2.CV_8U if self.dtype == np.uint8 else cv2.CV_16U
        h, w = shape
        fixed = np.random.default_rng(serial_seed(serial))
        u = np.linspace(-1.0, 1.0, w, dtype=np.float32)[None, :]
        v = np.linspace(-1.0, 1.0, h, dtype=np.float32)[:, None] * (h / w)
        r2 = (u * u + v * v) / (1.0 + (h / w) ** 2)  # 0 at the centre, 1 in the corners
        # vignetting as cos^4 of the field angle, its angle set so the corners get vignetting_corner
        c = spec.vignetting_corner
        tan2 = (c ** -0.5 - 1.0)  # cos^4 = 1 / (1 + tan^2)^2 at the corner
        vignetting = 1.0 / (1.0 + tan2 * r2) ** 2
        backlight = 1.0 + spec.backlight_gradient * 0.5 * u
        self.illumination = (vignetting * backlight * self._dust(fixed, h, w)).astype(np.float32)
        leak = spec.background_grey * (1.0 + spec.leak_rise * r2)
        self.leak = (self.illumination * leak).astype(np.float32)  # V * b
        n = h * w
        n_hot = int(round(spec.hot_pixel_fraction * n))
        n_dead = int(round(spec.dead_pixel_fraction * n))
        picked = fixed.choice(n, size=n_hot + n_dead, replace=False)
        self.hot_index, self.dead_index = picked[:n_hot], picked[n_hot:]
        lo, hi = np.log(HOT_GREY)
        self.hot_grey = np.exp(fixed.uniform(lo, hi, n_hot)).astype(np.float32)
        noise = np.random.default_rng(seed)
        self._noise = [np.clip(noise.normal(0.0, NOISE_SCALE, size=shape), -127, 127).astype(np.int8)
                       for _ in range(n_noise_frames)]
        self._next_noise = 0
        self._mean: tuple[object, np.ndarray | None, np.ndarray | None] | None = None  # key, mean, sigma / 16
        self._finished: list[np.ndarray | None] = []  # the frames made with each noise frame, for the key

    def _dust(self, rng: np.random.Generator, h: int, w: int) -> np.ndarray:
        """The dust shadows' transmission (1 where there is none)."""
        out = np.ones((h, w), dtype=np.float32)
        for _ in range(self.spec.dust_shadows):
            radius = rng.uniform(*DUST_RADIUS_PX)
            depth = rng.uniform(*DUST_DEPTH)
            cu, cv = rng.uniform(0, w), rng.uniform(0, h)
            pad = int(3 * radius)
            u0, u1 = max(0, int(cu) - pad), min(w, int(cu) + pad)
            v0, v1 = max(0, int(cv) - pad), min(h, int(cv) + pad)
            if u1 <= u0 or v1 <= v0:
                continue
            uu, vv = np.meshgrid(np.arange(u0, u1) - cu, np.arange(v0, v1) - cv)
            # an out-of-focus particle: a soft disc
            disc = 1.0 / (1.0 + np.exp((np.hypot(uu, vv) - radius) / (0.15 * radius)))
            out[v0:v1, u0:u1] *= (1.0 - depth * disc).astype(np.float32)
        return out

    def frame(self, radiance: np.ndarray, *, level: float, exposure_scale: float, gain: float,
              key: object | None = None) -> np.ndarray:
        """One frame of ``radiance`` (uint8, the sample's light at full backlight, nominal exposure):
        ``level`` the backlight's share, ``exposure_scale`` the exposure over the nominal, ``gain``
        linear.  ``key``: what ``radiance`` shows (None: new); while it stays, the frames made with
        each noise frame are kept and handed out again in turn (a copy each)."""
        full = (key, level, exposure_scale, gain)
        if key is None or self._mean is None or self._mean[0] != full:
            self._mean = (full, *self._noise_free(radiance, level, exposure_scale, gain))
            self._finished = [None] * len(self._noise)
        k = self._next_noise
        self._next_noise = (k + 1) % len(self._noise)
        done = self._finished[k]
        if done is None:
            _key, mean, sigma = self._mean
            done = cv2.add(mean, cv2.multiply(sigma, self._noise[k], dtype=cv2.CV_32F), dtype=self._cv_depth)
            if self.full_scale < np.iinfo(self.dtype).max:
                cv2.min(done, self.full_scale, dst=done)
            if key is None:
                return done
            self._finished[k] = done
            if all(f is not None for f in self._finished):
                self._mean = (full, None, None)  # every frame made: the float frames can go
        return done.copy()

    def _noise_free(self, radiance: np.ndarray, level: float, exposure_scale: float,
                    gain: float) -> tuple[np.ndarray, np.ndarray]:
        """The frame's mean and its noise's sigma (over NOISE_SCALE), in the format's grey levels."""
        spec = self.spec
        to_format = self.full_scale / 255.0
        k = exposure_scale * gain * to_format
        black = spec.black_level_grey * to_format
        lit = cv2.multiply(radiance, self.illumination, dtype=cv2.CV_32F)  # V * s
        mean = cv2.addWeighted(self.leak, k * level, lit, k, black, dst=lit)
        mean.flat[self.hot_index] += self.hot_grey * k  # dark current: exposure and gain, not the light
        mean.flat[self.dead_index] = black  # no response to light
        # variance in the format's grey levels: read noise, and shot noise of the electrons collected
        # (the signal, mean - black, is never negative); scaled to the int8 noise frames' unit
        e_per_grey = spec.full_well_e / self.full_scale  # electrons per grey level of the format, at 0 dB
        read = spec.read_noise_grey * gain * to_format
        per_signal = gain / e_per_grey / NOISE_SCALE ** 2
        variance = cv2.addWeighted(mean, per_signal, mean, 0.0, (read * read) / NOISE_SCALE ** 2 - black * per_signal)
        sigma = cv2.sqrt(variance, dst=variance)
        return mean, sigma
