"""Stage-aware simulated cameras: Fibrobot I's top view or, given a
:class:`~fibrobot_core.sim.optics.PinholeCamera`, one of Fibrobot II's tilted
views.  They render the scene where the XY and rotary stages put it, at the
zoom's pixel size, with the polarized-backlight look.  Noise frames are made
once and cycled, so a full 2452 x 2056 frame renders in a fraction of the
camera's 111 ms.  ``sensor`` (a profile's ``[cameras.simulated]``) makes it a
real camera's rendering (:mod:`fibrobot_core.sim.sensor`): uneven light,
vignetting, dust, shot and read noise, hot and dead pixels, Mono8 or Mono12,
and fibers whose brightness follows their angle to the crossed polarizers."""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np

from fibrobot_core.hardware.cameras import Camera
from fibrobot_core.hardware.profile_specs import SimulatedCameraSpec
from fibrobot_core.sim.markers import JawMarker
from fibrobot_core.sim.optics import PinholeCamera
from fibrobot_core.sim.render import DEFAULT_RENDER, RenderSettings, draw_fibers
from fibrobot_core.sim.scene import FiberScene
from fibrobot_core.sim.sensor import SensorModel, polarizer_factor
from fibrobot_core.sim.stage import scene_on_stage

NOMINAL_EXPOSURE_US = 20_000.0
GIGE_BYTES_S = 115e6  # a GigE Vision link's payload rate
MODEL = "simulated Manta G-504B"


def scene_fingerprint(scene: FiberScene) -> bytes:
    """A digest of everything in the scene a rendering depends on (a lifted fiber changes it)."""
    import hashlib

    h = hashlib.blake2b(digest_size=16)
    for f in scene.fibers:
        h.update(np.ascontiguousarray(f.centerline_um).tobytes())
        h.update(np.ascontiguousarray(f.brightness).tobytes())
        h.update(np.float64(f.width_um).tobytes())
    h.update(repr((scene.bonds, scene.debris, scene.field_um)).encode())
    return h.digest()


class SimCamera(Camera):
    def __init__(self, name: str, scene: FiberScene | Callable[[], FiberScene], *, clock,
                 um_per_px: Callable[[], float] | float,
                 geometry: PinholeCamera | Callable[[], PinholeCamera] | None = None,
                 stage: Callable[[], tuple[float, float, float]] | None = None,
                 axis_um: tuple[float, float] | None = None, image_shape: tuple[int, int] = (2056, 2452),
                 settings: RenderSettings = DEFAULT_RENDER, frame_interval_s: float = 1 / 9, seed: int = 0,
                 n_noise_frames: int = 4, markers: Callable[[], list[JawMarker]] | None = None,
                 calibration_light: Callable[[], bool] | None = None, backlight: Callable[[], bool] | None = None,
                 backlight_level: Callable[[], float] | None = None,
                 blur_sigma_px: Callable[[float | None], float] | None = None,
                 marker_offset_px: Callable[[], np.ndarray] | None = None, serial: str = "SIM",
                 sensor: SimulatedCameraSpec | None = None, phase_s: float = 0.0, transfer_s: float | None = None):
        """``geometry`` (or a callable giving it per frame, when the zoom can
        change) projects stage µm to pixels; without it the camera looks
        straight down at ``um_per_px``.  ``blur_sigma_px(z_um)`` gives the
        optics' blur per frame for an object at height z (None: the sample;
        default: the render settings' PSF).  ``marker_offset_px()`` shifts
        the jaw markers in this view per frame (simulated tracking noise).  ``serial``: the simulated
        camera's own serial number (the simulated rig's say where the camera sits; it seeds the
        sensor's fixed pattern).  ``sensor``: a real camera's flaws (None or ``ideal``: the ideal
        camera, a uniform dark background with constant noise).  ``phase_s``: where the free-running
        frame clock's ticks fall (two cameras are not synchronised); ``transfer_s``: a frame's
        transfer after its exposure (default: its bytes over a gigabit link)."""
        super().__init__(name, exposure_us=NOMINAL_EXPOSURE_US, model=MODEL, serial=serial)
        if sensor is not None and sensor.ideal:
            sensor = None
        self.sensor = None if sensor is None else SensorModel(sensor, shape=image_shape, serial=serial, seed=seed)
        self.pixel_format = "Mono8" if sensor is None else sensor.pixel_format
        self._scene = scene if callable(scene) else (lambda: scene)  # a callable: the sample changes
        self.clock = clock
        self._um_per_px = um_per_px if callable(um_per_px) else (lambda: float(um_per_px))
        self._stage = stage or (lambda: (0.0, 0.0, 0.0))
        h, w = image_shape
        self.image_shape = image_shape
        self.axis_um = axis_um
        self.settings = settings
        self.frame_interval_s = frame_interval_s
        self._geometry = geometry if callable(geometry) or geometry is None else (lambda: geometry)
        self._blur = blur_sigma_px or (lambda z_um: settings.psf_sigma_px)
        self._marker_offset = marker_offset_px
        self._markers = markers or (lambda: [])
        self._calibration_light = calibration_light or (lambda: False)
        self._backlight = backlight or (lambda: True)
        self._backlight_level = backlight_level or (lambda: 1.0)
        self._t0 = clock.now() + phase_s  # the free-running frame clock's phase
        self._last_k = -1
        bytes_per_px = 1.0 if self.pixel_format == "Mono8" else 1.5 if self.pixel_format == "Mono12p" else 2.0
        self.transfer_s = h * w * bytes_per_px / GIGE_BYTES_S if transfer_s is None else transfer_s
        self._rendered = None  # (key, radiance): the last rendering of the sample
        self._noise = []
        if self.sensor is not None:
            return  # the sensor model's own background and noise
        rng = np.random.default_rng(seed)
        lo, hi = settings.background
        gradient = np.linspace(lo, hi, w, dtype=np.float32)[None, :]
        # background + sensor noise, made once (clipped at 0: the background is dark, not negative)
        self._noise = [np.clip(gradient + rng.normal(0.0, settings.noise_sigma, size=(h, w)), 0, 255).astype(np.uint8)
                       for _ in range(n_noise_frames)]

    @property
    def scene(self) -> FiberScene:
        """The sample as it lies now."""
        return self._scene()

    @property
    def geometry(self) -> PinholeCamera | None:
        """The camera's true projection now (the simulator's secret)."""
        return None if self._geometry is None else self._geometry()

    def _exposure_start(self) -> float:
        """The exposure start of the frame this grab gets (waiting for its delivery if it is not there):
        the camera free-runs, frame k exposed from ``t0 + k * frame_interval_s`` and delivered after
        its exposure and transfer; a grab gets the newest frame delivered, the ones it skipped are
        dropped.  Right after a move a grab so gets a frame exposed before the move ended."""
        latency = self.exposure_us * 1e-6 + self.transfer_s
        period = self.frame_interval_s
        now = self.clock.now()
        k = math.floor((now - latency - self._t0) / period + 1e-9)
        if k <= self._last_k:
            k = self._last_k + 1
        elif self._last_k >= 0:
            self.dropped += k - self._last_k - 1
        self._last_k = k
        start = self._t0 + k * period
        wait = start + latency - now
        if wait > 0:
            self.clock.sleep(wait)  # the camera's frame rate
        return start

    def _do_grab(self, timeout_s: float) -> tuple[np.ndarray, float, float]:
        start = self._exposure_start()
        now = self.clock.now()
        # the content is rendered at delivery (the sample as it lies then), stamped with its exposure start
        x_um, y_um, angle_deg = self._stage()
        um_per_px = self._um_per_px()
        h, w = self.image_shape
        axis = self.axis_um or (w * um_per_px / 2, h * um_per_px / 2)
        scene = self.scene
        geometry = self.geometry
        project = None if geometry is None else geometry.project
        backlight = bool(self._backlight())
        sigma = self._blur(None)
        # a sample that has not moved under unchanged optics and light looks the same (but for the
        # sensor noise, added below): the last rendering is reused, as the live view grabs at 10 Hz
        key = (x_um, y_um, angle_deg, um_per_px, backlight, sigma, id(geometry), scene_fingerprint(scene))
        if self._rendered is not None and self._rendered[0] == key:
            radiance = self._rendered[1]
        else:
            view = scene_on_stage(scene, angle_deg=angle_deg, xy_um=(x_um, y_um), axis_um=axis)
            if backlight:
                gain = None if self.sensor is None else (lambda uv: polarizer_factor(uv, self.sensor.spec))
                radiance, _truth = draw_fibers(view, um_per_px=um_per_px, image_shape=self.image_shape,
                                               project=project, segments_per_call=8, dtype=np.uint8,
                                               brightness_factor=gain)
            else:
                radiance = np.zeros(self.image_shape, dtype=np.uint8)
            if sigma > 0:
                radiance = cv2.GaussianBlur(radiance, (0, 0), sigma)
            self._rendered = (key, radiance)
        level = float(self._backlight_level()) if backlight else 1.0
        if level != 1.0:  # the fibers shine with the backlight's intensity (the markers with their own light)
            radiance = cv2.convertScaleAbs(radiance, alpha=level)
        markers = self._markers() if self._calibration_light() else []
        if markers:
            radiance = np.maximum(radiance, self._draw_markers(markers, project, um_per_px))
        if self.sensor is not None:
            return self.sensor.frame(radiance, level=level if backlight else 0.0,
                                     exposure_scale=self.exposure_us / NOMINAL_EXPOSURE_US,
                                     gain=10 ** (self.gain_db / 20), key=None if markers else key), now, start
        scale = self.exposure_us / NOMINAL_EXPOSURE_US * 10 ** (self.gain_db / 20)
        if scale != 1.0:
            radiance = cv2.convertScaleAbs(radiance, alpha=scale)  # saturates at 255, as a sensor does
        return cv2.add(radiance, self._noise[self._index % len(self._noise)]), now, start

    def _draw_markers(self, markers: list[JawMarker], project, um_per_px: float) -> np.ndarray:
        """The jaws under the calibration light, blurred for their own height,
        shifted by the marker offset (simulated tracking noise) if one is set."""
        base = project or (lambda pts: np.asarray(pts)[:, :2] / um_per_px)
        offset = np.zeros(2) if self._marker_offset is None else np.asarray(self._marker_offset(), dtype=float)
        h, w = self.image_shape
        layer = np.zeros(self.image_shape, dtype=np.uint8)
        for marker in markers:
            outline = base(marker.outline_um()) + offset
            sigma = self._blur(float(marker.origin_um[2]))  # each jaw blurred for its own height
            pad = int(np.ceil(3 * sigma)) + 2
            u0, v0 = np.floor(outline.min(axis=0)).astype(int) - pad
            u1, v1 = np.ceil(outline.max(axis=0)).astype(int) + pad
            u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, w), min(v1, h)
            if u1 <= u0 or v1 <= v0:
                continue  # out of this view
            canvas = np.zeros((v1 - v0, u1 - u0), dtype=np.uint8)
            corner = np.array([u0, v0], dtype=float)
            marker.draw(canvas, lambda pts, corner=corner: base(pts) + offset - corner, um_per_px)
            if sigma > 0:
                canvas = cv2.GaussianBlur(canvas, (0, 0), sigma)
            np.maximum(layer[v0:v1, u0:u1], canvas, out=layer[v0:v1, u0:u1])
        return layer


SimTopCamera = SimCamera  # Fibrobot I's single top view is a SimCamera without geometry
