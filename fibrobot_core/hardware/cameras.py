"""Cameras: the interface, a replay camera, the GenICam adapter, and the
acquisition worker with its one-slot latest-frame buffer.

A camera's public methods validate (exposure and gain ranges) before the
implementation's ``_do_*`` runs (python-microscope's template methods).  The
GenICam adapter needs the optional ``harvesters`` package and a GenTL
producer (``.cti``, e.g. Vimba X's ``VimbaGigETL.cti``); when either is
missing :func:`genicam_status` says so and the application falls back to the
simulated cameras -- never a crash.
"""

from __future__ import annotations

import glob
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from psygnal import Signal

from fibrobot_core.errors import BadInputError, CommTimeout, DeviceError, LimitError
from fibrobot_core.vision.bit_depth import bits_of_pixel_format
from fibrobot_core.vision.frames import as_grey_frame, read_image

EXPOSURE_RANGE_US = (10.0, 10_000_000.0)
GAIN_RANGE_DB = (0.0, 40.0)


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # 2D uint8 or uint16, row-major
    index: int
    timestamp_s: float  # the camera's clock (monotonic or simulated)
    exposure_us: float
    gain_db: float
    camera: str


class Camera:
    """``name``: the rig profile's name for it; ``model`` and ``serial``: what the device says it is
    (GenICam's DeviceModelName and DeviceSerialNumber; "" when it says nothing, as a replay), stored
    with every calibration made with it and checked when one is loaded.  ``pixel_format``: the GenICam
    PFNC name of its frames ("Mono8"; "Mono12": 12-bit data in a uint16 frame, aligned low; ...), whose
    ``significant_bits`` the analysis of its live frames uses."""

    name = "camera"
    pixel_format = "Mono8"

    def __init__(self, name: str, *, exposure_us: float = 20_000.0, gain_db: float = 0.0, model: str = "",
                 serial: str = ""):
        self.name = name
        self.model = model
        self.serial = serial
        self._exposure_us = exposure_us
        self._gain_db = gain_db
        self._index = 0

    @property
    def significant_bits(self) -> int:
        """The bits of each pixel that carry data (8 for Mono8, 12 for Mono12 and Mono12p)."""
        return bits_of_pixel_format(self.pixel_format)

    @property
    def exposure_us(self) -> float:
        return self._exposure_us

    @property
    def gain_db(self) -> float:
        return self._gain_db

    def set_exposure_us(self, value: float) -> None:
        lo, hi = EXPOSURE_RANGE_US
        if not (isinstance(value, (int, float)) and lo <= value <= hi):
            raise LimitError(f"{self.name}: exposure {value!r} µs is outside {lo:g} .. {hi:g} µs")
        self._do_set_exposure(float(value))
        self._exposure_us = float(value)

    def set_gain_db(self, value: float) -> None:
        lo, hi = GAIN_RANGE_DB
        if not (isinstance(value, (int, float)) and lo <= value <= hi):
            raise LimitError(f"{self.name}: gain {value!r} dB is outside {lo:g} .. {hi:g} dB")
        self._do_set_gain(float(value))
        self._gain_db = float(value)

    def grab(self, timeout_s: float = 2.0) -> Frame:
        image, timestamp = self._do_grab(timeout_s)
        self._index += 1
        return Frame(image, self._index, timestamp, self._exposure_us, self._gain_db, self.name)

    def close(self) -> None:
        pass

    # implementations
    def _do_set_exposure(self, value_us: float) -> None:
        pass

    def _do_set_gain(self, value_db: float) -> None:
        pass

    def _do_grab(self, timeout_s: float) -> tuple[np.ndarray, float]:
        raise DeviceError(f"{self.name}: this camera cannot grab frames")


class ReplayCamera(Camera):
    """Frames from image files (a list or a glob pattern) or a video file,
    in order, looping; for offline work on recorded runs.  ``serial``: the
    recorded camera's, if the profile gives it (a replay has no device to ask)."""

    VIDEO_SUFFIXES = (".avi", ".mp4", ".mkv", ".mov")

    def __init__(self, name: str, source: str | list[str], *, loop: bool = True, serial: str = ""):
        super().__init__(name, model="replay", serial=serial)
        self.loop = loop
        self._video = None
        if isinstance(source, str) and Path(source).suffix.lower() in self.VIDEO_SUFFIXES:
            import cv2

            if not Path(source).exists():
                raise BadInputError(f"{name}: no such video file {source}")
            self._video = cv2.VideoCapture(source)
            if not self._video.isOpened():
                raise BadInputError(f"{name}: cannot open video {source}")
            self._paths: list[str] = []
        else:
            paths = sorted(glob.glob(source)) if isinstance(source, str) else list(source)
            if not paths:
                raise BadInputError(f"{name}: no images match {source!r}")
            self._paths = paths
        self._next = 0

    def _do_grab(self, timeout_s: float) -> tuple[np.ndarray, float]:
        if self._video is not None:
            import cv2

            ok, bgr = self._video.read()
            if not ok and self.loop:
                self._video.set(cv2.CAP_PROP_POS_FRAMES, 0)
                ok, bgr = self._video.read()
            if not ok:
                raise DeviceError(f"{self.name}: the video has no more frames")
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), time.monotonic()
        if self._next >= len(self._paths):
            if not self.loop:
                raise DeviceError(f"{self.name}: no more images to replay")
            self._next = 0
        path = self._paths[self._next]
        self._next += 1
        frame, _warnings = as_grey_frame(read_image(path), name=path)
        return frame, time.monotonic()

    def close(self) -> None:
        if self._video is not None:
            self._video.release()


def genicam_status(cti_path: str | None = None) -> str | None:
    """None when GenICam cameras can be used, else why not (one line)."""
    try:
        import harvesters  # noqa: F401
    except ImportError:
        return "GenICam cameras need the optional 'harvesters' package: pip install 'fibrobot[cameras]'"
    if cti_path is None:
        return "no GenTL producer (.cti) configured: install Vimba X and give its VimbaGigETL.cti in the rig profile"
    if not Path(cti_path).exists():
        return f"the GenTL producer {cti_path} does not exist"
    return None


def device_identity(nodes, name: str) -> tuple[str, str]:
    """(model, serial number) from a GenICam node map: the SFNC's DeviceModelName and
    DeviceSerialNumber (older Allied Vision GigE firmware names the serial DeviceID)."""

    def read(*features: str) -> str | None:
        for feature in features:
            try:
                value = getattr(nodes, feature).value
            except Exception:  # noqa: BLE001 - a feature the camera lacks (genicam raises several types)
                continue
            if value not in (None, ""):
                return str(value).strip()
        return None

    serial = read("DeviceSerialNumber", "DeviceID")
    if serial is None:
        raise DeviceError(f"{name}: the camera reports no serial number (DeviceSerialNumber, DeviceID): "
                          "calibrations could not be checked against it")
    return read("DeviceModelName") or "", serial


class GenICamCamera(Camera):
    """A GigE Vision camera through harvesters (Allied Vision Manta G-504B)."""

    def __init__(self, name: str, *, serial_number: str, cti_path: str):
        super().__init__(name)
        problem = genicam_status(cti_path)
        if problem:
            raise DeviceError(f"{name}: {problem}")
        from harvesters.core import Harvester

        self._h = Harvester()
        self._h.add_file(cti_path)
        self._h.update()
        try:
            self._ia = self._h.create({"serial_number": serial_number})
        except Exception as exc:  # noqa: BLE001 - harvesters raises several types
            self._h.reset()
            raise DeviceError(f"{name}: camera {serial_number} not found ({exc})") from exc
        self._nodes = self._ia.remote_device.node_map
        try:
            self.model, self.serial = device_identity(self._nodes, name)
            try:
                self.pixel_format = str(self._nodes.PixelFormat.value)  # what the analysis reads its bits from
            except Exception:  # noqa: BLE001 - a camera without the feature: Mono8 assumed
                self.pixel_format = "Mono8"
            if self.serial != serial_number:
                raise DeviceError(f"{name}: asked for camera {serial_number}, the one opened says it is "
                                  f"{self.serial}: check the profile's serial")
        except BaseException:
            self._ia.destroy()
            self._h.reset()
            raise
        self._ia.start()

    def _do_set_exposure(self, value_us: float) -> None:
        self._nodes.ExposureTimeAbs.value = value_us

    def _do_set_gain(self, value_db: float) -> None:
        self._nodes.Gain.value = value_db

    def _do_grab(self, timeout_s: float) -> tuple[np.ndarray, float]:
        try:
            with self._ia.fetch(timeout=timeout_s) as buffer:
                c = buffer.payload.components[0]
                return c.data.reshape(c.height, c.width).copy(), time.monotonic()
        except Exception as exc:  # noqa: BLE001
            raise CommTimeout(f"{self.name}: no frame within {timeout_s:g} s ({exc})") from exc

    def close(self) -> None:
        self._ia.stop()
        self._ia.destroy()
        self._h.reset()


class AcquisitionWorker:
    """Grabs frames in its own thread into a one-slot buffer: the consumer
    always gets the newest frame; frames it never took count as dropped."""

    frame_ready = Signal(object)  # Frame
    error = Signal(str)

    def __init__(self, camera: Camera, *, timeout_s: float = 2.0):
        self.camera = camera
        self.timeout_s = timeout_s
        self.grabbed = 0
        self.dropped = 0
        self._slot: Frame | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"grab-{camera.name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout_s)

    def latest(self) -> Frame | None:
        """The newest frame not taken yet (None if there is none)."""
        with self._lock:
            frame, self._slot = self._slot, None
            return frame

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frame = self.camera.grab(self.timeout_s)
            except DeviceError as exc:
                self.error.emit(str(exc))
                self._stop.wait(0.5)
                continue
            with self._lock:
                if self._slot is not None:
                    self.dropped += 1
                self._slot = frame
                self.grabbed += 1
            self.frame_ready.emit(frame)
