"""The GenICam camera driver (Allied Vision Manta G-504B) through harvesters.

It needs the optional ``harvesters`` package and a GenTL producer (``.cti``,
e.g. Vimba X's ``VimbaGigETL.cti``); when either is missing
:func:`genicam_status` says so and the application falls back to the
simulated cameras -- never a crash.  Features are looked up by name at run
time (SFNC names, and Allied Vision's older GigE ones where they differ).

At opening (:meth:`GenICamCamera.on_acquirer`, before acquisition starts,
while the features are writable):

- **identity**: ``DeviceModelName`` and ``DeviceSerialNumber`` (or
  ``DeviceID``), checked against the profile's serial;
- **pixel format**: the profile's (``Mono8``, ``Mono12``, ``Mono12p``) set
  on ``PixelFormat`` if the camera offers it, and read back: a format it does
  not offer, or does not keep, is refused in one line (packed Mono12p is
  unpacked to uint16: :mod:`.pixel_formats`);
- **exposure timing**: where the camera has ``TriggerSoftware``, frame start
  on the software trigger (``TriggerSelector = FrameStart``, ``TriggerMode =
  On``, ``TriggerSource = Software``): each grab triggers one exposure, so a
  frame asked for after a move settled is exposed after it by construction;
  otherwise free-running.  Either way the camera's timestamp clock is latched
  against the rig's (``TimestampLatch``/``TimestampLatchValue``, or
  ``GevTimestampControlLatch``/``GevTimestampValue`` with
  ``GevTimestampTickFrequency``), and each buffer's timestamp
  (``timestamp_ns``) becomes its exposure start on the rig's clock.  Without
  a latch the exposure start is the trigger's time, or, free-running, the
  arrival less the exposure and a frame period (earlier than the truth: a
  frame is rather counted stale than taken for a settled one).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

from fibrobot_core.clock import RealClock
from fibrobot_core.errors import CommTimeout, DeviceError
from fibrobot_core.hardware.cameras import Camera
from fibrobot_core.hardware.pixel_formats import image_of_buffer

DEFAULT_FRAME_PERIOD_S = 1 / 9  # the Manta G-504B's full-frame rate, when the camera does not say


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


def _feature(nodes, *names: str):
    """The first of the features ``names`` the node map has, or None (genicam raises several types)."""
    for name in names:
        try:
            return getattr(nodes, name)
        except Exception:  # noqa: BLE001 - a feature the camera lacks
            continue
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


def set_pixel_format(nodes, pixel_format: str, name: str) -> str:
    """Set ``PixelFormat`` to ``pixel_format`` if the camera offers it, and read it back."""
    node = _feature(nodes, "PixelFormat")
    if node is None:
        if pixel_format == "Mono8":
            return "Mono8"  # a camera without the feature sends Mono8
        raise DeviceError(f"{name}: the camera has no PixelFormat feature: it cannot be set to {pixel_format}; "
                          'give pixel_format = "Mono8" in its [[cameras]] entry')
    offered = [str(v) for v in getattr(node, "symbolics", ())]
    if offered and pixel_format not in offered:
        raise DeviceError(f"{name}: the camera does not offer pixel format {pixel_format} (it offers "
                          f"{', '.join(offered)}): change [[cameras]] pixel_format")
    try:
        node.value = pixel_format
    except Exception as exc:  # noqa: BLE001 - genicam's access and logical errors
        raise DeviceError(f"{name}: the camera refused pixel format {pixel_format} ({exc})") from exc
    now = str(node.value)
    if now != pixel_format:
        raise DeviceError(f"{name}: pixel format {pixel_format} set, the camera reads back {now}: check its "
                          "firmware and the [[cameras]] pixel_format")
    return now


class GenICamCamera(Camera):
    """A GigE Vision camera through harvesters (Allied Vision Manta G-504B)."""

    def __init__(self, name: str, *, serial_number: str, cti_path: str, pixel_format: str = "Mono8", clock=None):
        problem = genicam_status(cti_path)
        if problem:
            raise DeviceError(f"{name}: {problem}")
        from harvesters.core import Harvester

        harvester = Harvester()
        harvester.add_file(cti_path)
        harvester.update()
        try:
            ia = harvester.create({"serial_number": serial_number})
        except Exception as exc:  # noqa: BLE001 - harvesters raises several types
            harvester.reset()
            raise DeviceError(f"{name}: camera {serial_number} not found ({exc})") from exc
        self._setup(name, ia, harvester, serial_number, pixel_format, clock)

    @classmethod
    def on_acquirer(cls, name: str, ia, *, serial_number: str, pixel_format: str = "Mono8",
                    clock=None) -> GenICamCamera:
        """The camera on an image acquirer already created (harvesters' ``ImageAcquirer``, or the
        simulated device's)."""
        cam = cls.__new__(cls)
        cam._setup(name, ia, None, serial_number, pixel_format, clock)
        return cam

    def _setup(self, name: str, ia, harvester, serial_number: str, pixel_format: str, clock) -> None:
        Camera.__init__(self, name)
        self._ia, self._h = ia, harvester
        self.clock = clock or RealClock()
        self._nodes = ia.remote_device.node_map
        self._triggers: deque[float] = deque()  # the rig's time of each trigger not fetched yet
        try:
            self.model, self.serial = device_identity(self._nodes, name)
            if self.serial != serial_number:
                raise DeviceError(f"{name}: asked for camera {serial_number}, the one opened says it is "
                                  f"{self.serial}: check the profile's serial")
            self.pixel_format = set_pixel_format(self._nodes, pixel_format, name)
            self.triggered = self._software_trigger()
            self._clock_offset_s = self._latch_clock()
        except BaseException:
            self._release()
            raise
        self._last_frame_id = None
        ia.start()

    def _software_trigger(self) -> bool:
        """Frame start on the software trigger, if the camera has one (else it stays free-running)."""
        nodes = self._nodes
        if _feature(nodes, "TriggerSoftware") is None or _feature(nodes, "TriggerMode") is None:
            return False
        try:
            if _feature(nodes, "TriggerSelector") is not None:
                nodes.TriggerSelector.value = "FrameStart"
            nodes.TriggerMode.value = "On"
            nodes.TriggerSource.value = "Software"
        except Exception as exc:  # noqa: BLE001
            raise DeviceError(f"{self.name}: the camera did not take the software trigger settings ({exc})") from exc
        return True

    def _latch_clock(self) -> float | None:
        """Rig time minus camera time (s), from latching the camera's timestamp; None without a latch."""
        nodes = self._nodes
        latch = _feature(nodes, "TimestampLatch", "GevTimestampControlLatch")
        value = _feature(nodes, "TimestampLatchValue", "GevTimestampValue")
        if latch is None or value is None:
            return None
        tick = _feature(nodes, "GevTimestampTickFrequency")
        hz = float(tick.value) if tick is not None else 1e9
        before = self.clock.now()
        latch.execute()
        ticks = float(value.value)
        after = self.clock.now()
        return (before + after) / 2 - ticks / hz

    def _release(self) -> None:
        self._ia.destroy()
        if self._h is not None:
            self._h.reset()

    def _do_set_exposure(self, value_us: float) -> None:
        _feature(self._nodes, "ExposureTimeAbs", "ExposureTime").value = value_us

    def _do_set_gain(self, value_db: float) -> None:
        self._nodes.Gain.value = value_db

    def _do_trigger(self) -> None:
        self._triggers.append(self.clock.now())
        self._nodes.TriggerSoftware.execute()

    def _frame_period_s(self) -> float:
        rate = _feature(self._nodes, "AcquisitionFrameRateAbs", "AcquisitionFrameRate")
        try:
            return 1.0 / float(rate.value) if rate is not None and float(rate.value) > 0 else DEFAULT_FRAME_PERIOD_S
        except Exception:  # noqa: BLE001
            return DEFAULT_FRAME_PERIOD_S

    def _do_grab(self, timeout_s: float) -> tuple:
        try:
            with self._ia.fetch(timeout=timeout_s) as buffer:
                arrived = self.clock.now()
                c = buffer.payload.components[0]
                image = image_of_buffer(c.data, c.width, c.height, self.pixel_format)
                stamp_ns = getattr(buffer, "timestamp_ns", None)
                frame_id = getattr(buffer, "frame_id", None)
        except DeviceError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise CommTimeout(f"{self.name}: no frame within {timeout_s:g} s ({exc})") from exc
        if frame_id is not None and self._last_frame_id is not None and frame_id > self._last_frame_id + 1:
            self.dropped += frame_id - self._last_frame_id - 1  # exposed and sent, never fetched
        self._last_frame_id = frame_id
        triggered_at = self._triggers.popleft() if self._triggers else None
        if self._clock_offset_s is not None and stamp_ns:
            start = stamp_ns * 1e-9 + self._clock_offset_s
        elif triggered_at is not None:
            start = triggered_at
        else:
            start = arrived - self.exposure_us * 1e-6 - self._frame_period_s()
        return image, arrived, start

    def close(self) -> None:
        self._ia.stop()
        self._release()

