"""Cameras: the interface, a replay camera, and the acquisition worker with
its one-slot latest-frame buffer (the GenICam driver is
:mod:`fibrobot_core.hardware.genicam`).

A camera's public methods validate (exposure and gain ranges) before the
implementation's ``_do_*`` runs (python-microscope's template methods).

**Settled frames.**  Every :class:`Frame` carries its exposure start on the
rig's clock.  A procedure asks for a frame exposed after a time
(:meth:`Camera.grab_after`: when the last move settled): older frames still
in the camera's buffer are discarded and counted as ``stale``, beside the
``dropped`` ones (frames the camera exposed that nobody fetched).  A camera
that exposes on a software trigger (``triggered``) is triggered by the grab,
or beforehand by :meth:`Camera.trigger` (both views of a stereo pair at
once: :mod:`fibrobot_core.hardware.frame_sync`).
"""

from __future__ import annotations

import glob
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from psygnal import Signal

from fibrobot_core.errors import BadInputError, DeviceError, LimitError
from fibrobot_core.vision.bit_depth import bits_of_pixel_format
from fibrobot_core.vision.frames import as_grey_frame, read_image

EXPOSURE_RANGE_US = (10.0, 10_000_000.0)
GAIN_RANGE_DB = (0.0, 40.0)
MAX_STALE = 10  # frames a grab after a time may discard before it gives up (a camera's buffers hold a few)


class StaleFrames(DeviceError):
    """No frame exposed after the time asked for came within the frames allowed."""


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # 2D uint8 or uint16, row-major
    index: int
    timestamp_s: float  # when it was delivered, on the rig's clock (monotonic or simulated)
    exposure_us: float
    gain_db: float
    camera: str
    exposure_start_s: float  # when its exposure began, on the rig's clock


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
        self.stale = 0  # frames discarded because they were exposed before the time asked for
        self.dropped = 0  # frames the camera exposed that were never fetched (newer ones took their place)
        self._pending = 0  # software triggers whose frame has not been fetched yet

    triggered = False  # True: it exposes one frame per software trigger, rather than free-running

    @property
    def significant_bits(self) -> int:
        """The bits of each pixel that carry data (8 for Mono8, 12 for Mono12 and Mono12p)."""
        return bits_of_pixel_format(self.pixel_format)

    @property
    def grabbed(self) -> int:
        """Frames fetched so far (stale ones included)."""
        return self._index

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

    def trigger(self) -> None:
        """Expose a frame now (a triggered camera; a free-running one exposes anyway): fetched by the
        next grab."""
        if self.triggered:
            self._do_trigger()
            self._pending += 1

    def grab(self, timeout_s: float = 2.0) -> Frame:
        """The next frame (a triggered camera is triggered first unless a trigger is pending)."""
        if self.triggered and self._pending == 0:
            self.trigger()
        image, timestamp, *start = self._do_grab(timeout_s)
        self._pending = max(0, self._pending - 1)
        self._index += 1
        return Frame(image, self._index, timestamp, self._exposure_us, self._gain_db, self.name,
                     start[0] if start else timestamp)

    def grab_after(self, since_s: float, timeout_s: float = 2.0, *, max_stale: int = MAX_STALE,
                   count_stale: bool = True) -> Frame:
        """The first frame exposed at or after ``since_s`` (the rig's clock): the older ones the
        camera still holds are discarded and counted (``stale``; not ``count_stale``: a retake)."""
        newest = None
        for _ in range(max_stale + 1):
            frame = self.grab(timeout_s)
            if frame.exposure_start_s >= since_s:
                return frame
            self.stale += count_stale
            newest = frame
        raise StaleFrames(f"{self.name}: no frame exposed after the last move settled (at {since_s:.3f} s) in "
                          f"{max_stale + 1} frames, the newest exposed at {newest.exposure_start_s:.3f} s: "
                          "check the camera's clock and trigger settings, then try again")

    def close(self) -> None:
        pass

    # implementations
    def _do_set_exposure(self, value_us: float) -> None:
        pass

    def _do_set_gain(self, value_db: float) -> None:
        pass

    def _do_grab(self, timeout_s: float) -> tuple[np.ndarray, float] | tuple[np.ndarray, float, float]:
        """(image, delivered at[, exposure started at]) on the rig's clock; without the third, the
        exposure is taken to start when the frame is delivered (a replay)."""
        raise DeviceError(f"{self.name}: this camera cannot grab frames")

    def _do_trigger(self) -> None:
        raise DeviceError(f"{self.name}: this camera has no software trigger")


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
