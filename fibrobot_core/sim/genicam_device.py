"""A simulated GigE Vision camera behind harvesters' interface: what the
GenICam driver is given by ``Harvester.create`` (an image acquirer with a
remote device's node map, ``start``/``stop``/``destroy`` and ``fetch``), so
the real driver code runs against it.

The node map holds what the driver uses: identity, ``PixelFormat`` (an
enumeration with the entries the camera offers, writable only while not
acquiring), width and height, exposure and gain, the trigger features
(``TriggerSoftware`` only if ``trigger``) and a timestamp latch on the
device's own clock (``device_clock_offset_s`` from the rig's).  Frames are
exposed on each software trigger, or free-running every ``frame_period_s``;
each is delivered after its exposure and transfer, with the device's
timestamp of its exposure start, its pixels in the format set (Mono12p
packed, as sent on the wire) from ``source()`` (12-bit values).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from contextlib import contextmanager
from types import SimpleNamespace

import numpy as np

from fibrobot_core.hardware.pixel_formats import pack_mono12p

TRANSFER_S = 0.04  # the frame's transfer over the link after its exposure


class _Value:
    def __init__(self, value):
        self.value = value


class _Enumeration:
    def __init__(self, device, value: str, symbolics: tuple[str, ...], *, locked_while_acquiring: bool = False):
        self._device, self._value, self.symbolics = device, value, list(symbolics)
        self._locked = locked_while_acquiring
        self.ignores_writes = False  # a camera that accepts a write and keeps its old value

    @property
    def value(self) -> str:
        return self._value

    @value.setter
    def value(self, value: str) -> None:
        if self._locked and self._device.acquiring:
            raise RuntimeError("AccessException: the feature is not writable while acquiring")
        if value not in self.symbolics:
            raise RuntimeError(f"LogicalErrorException: {value} is not an entry of this enumeration")
        if not self.ignores_writes:
            self._value = value


class _Command:
    def __init__(self, fn: Callable[[], None]):
        self.execute = fn


class SimGenICamDevice:
    def __init__(self, clock, *, serial: str, shape: tuple[int, int], source: Callable[[], np.ndarray],
                 formats: tuple[str, ...] = ("Mono8", "Mono12", "Mono12p"), trigger: bool = True,
                 device_clock_offset_s: float = -1000.0, frame_period_s: float = 1 / 9,
                 model: str = "simulated Manta G-504B"):
        self.clock, self.shape, self.source = clock, shape, source
        self.frame_period_s, self.device_clock_offset_s = frame_period_s, device_clock_offset_s
        self.acquiring = self.destroyed = False
        self.exposures = 0
        self.delivered_exposure_starts: list[float] = []  # the rig's time each fetched frame's exposure began
        self._queue: deque[float] = deque()  # exposure starts (rig time) of frames triggered, not fetched
        self._latched = 0
        self._started_at = None
        self._next_free = 0
        self._frame_id = 0
        h, w = shape
        nodes = SimpleNamespace(
            DeviceModelName=_Value(model), DeviceSerialNumber=_Value(serial), Width=_Value(w), Height=_Value(h),
            PixelFormat=_Enumeration(self, formats[0], formats, locked_while_acquiring=True),
            ExposureTimeAbs=_Value(20_000.0), Gain=_Value(0.0),
            TriggerSelector=_Enumeration(self, "FrameStart", ("FrameStart",)),
            TriggerMode=_Enumeration(self, "Off", ("Off", "On")),
            TriggerSource=_Enumeration(self, "Freerun", ("Freerun", "FixedRate", "Software", "Line1")),
            GevTimestampControlLatch=_Command(self._latch), GevTimestampValue=_Value(0),
            GevTimestampTickFrequency=_Value(1_000_000_000), AcquisitionFrameRateAbs=_Value(1 / frame_period_s))
        if trigger:
            nodes.TriggerSoftware = _Command(self._trigger)
        self.node_map = nodes
        self.remote_device = SimpleNamespace(node_map=nodes)

    # the device's own clock
    def _device_ns(self, rig_s: float) -> int:
        return int(round((rig_s - self.device_clock_offset_s) * 1e9))

    def _latch(self) -> None:
        self.node_map.GevTimestampValue.value = self._device_ns(self.clock.now())

    def _software_triggered(self) -> bool:
        n = self.node_map
        return n.TriggerMode.value == "On" and n.TriggerSource.value == "Software"

    def _trigger(self) -> None:
        if self.acquiring and self._software_triggered():
            self._queue.append(self.clock.now())
            self.exposures += 1

    def _latency_s(self) -> float:
        return self.node_map.ExposureTimeAbs.value * 1e-6 + TRANSFER_S

    # harvesters' ImageAcquirer
    def start(self) -> None:
        self.acquiring = True
        self._started_at = self.clock.now()
        self._next_free = 0

    def stop(self) -> None:
        self.acquiring = False

    def destroy(self) -> None:
        self.acquiring = False
        self.destroyed = True

    def _next_exposure(self, timeout: float) -> float:
        """The exposure start (rig time) of the next frame to fetch, once delivered (waits for it)."""
        latency = self._latency_s()
        if self._software_triggered():
            if not self._queue:
                self.clock.sleep(timeout)
                raise TimeoutError("no buffer: the camera waits for its trigger")
            start = self._queue.popleft()
            self._frame_id += 1
        else:  # free-running: the newest frame delivered by now, or the next one
            k = math.floor((self.clock.now() - latency - self._started_at) / self.frame_period_s)
            k = max(k, self._next_free)
            self._next_free = k + 1
            start = self._started_at + k * self.frame_period_s
            self.exposures += 1
            self._frame_id = k + 1  # the device's frame counter: the ones skipped were sent, never fetched
        wait = start + latency - self.clock.now()
        if wait > timeout:
            self.clock.sleep(timeout)
            raise TimeoutError("no buffer within the timeout")
        if wait > 0:
            self.clock.sleep(wait)
        return start

    @contextmanager
    def fetch(self, *, timeout: float = 0):
        start = self._next_exposure(timeout)
        image12 = np.asarray(self.source(), dtype=np.uint16)
        fmt = self.node_map.PixelFormat.value
        if fmt == "Mono8":
            data = (image12 >> 4).astype(np.uint8).ravel()
        elif fmt in ("Mono12p", "Mono12Packed"):
            data = pack_mono12p(image12)
        else:
            data = image12.ravel().copy()
        self.delivered_exposure_starts.append(start)
        h, w = self.shape
        component = SimpleNamespace(data=data, width=w, height=h, data_format=fmt)
        yield SimpleNamespace(payload=SimpleNamespace(components=[component]), timestamp_ns=self._device_ns(start),
                              frame_id=self._frame_id)
