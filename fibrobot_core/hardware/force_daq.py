"""A force sensor whose amplifier gives a voltage, read on an analog input of an NI DAQ:
``force = (volts - offset_V) * sensitivity_uN_per_V``; :meth:`tare` measures ``offset_V`` again
(the mean of :data:`TARE_READS` readings, the sensor unloaded).

Through NI's ``nidaqmx`` package (the optional ``daq`` extra: ``pip install 'fibrobot[daq]'``, and
NI-DAQmx itself), imported only when such a sensor is opened.  The calls are those of NI's own
examples (``nidaqmx.Task()``, ``task.ai_channels.add_ai_voltage_chan(physical_channel, min_val=,
max_val=)``, ``task.read()`` -- one on-demand sample of the one channel, in volts --,
``task.close()``; errors derive from ``nidaqmx.errors.Error``).
"""

from __future__ import annotations

from fibrobot_core.errors import DeviceError
from fibrobot_core.hardware.force_sensors import ForceSensor
from fibrobot_core.hardware.profile_force import VOLTS, DaqForceSpec

INSTALL = ("NI-DAQmx force sensors need the optional 'nidaqmx' package: pip install 'fibrobot[daq]' (and "
           "NI-DAQmx from NI)")
TARE_READS = 50
RAIL_FRACTION = 0.999  # an input within 0.1 % of its range's end is taken as clipped


def _import_nidaqmx():
    try:
        import nidaqmx
    except ImportError:
        return None
    return nidaqmx


class DaqForceSensor(ForceSensor):
    """``module``: ``nidaqmx``, or an object of its shape (the simulated DAQ)."""

    kind = "daq"

    def __init__(self, spec: DaqForceSpec, clock, module=None, calibration=None):
        super().__init__(spec.name, spec.attached_to, range_uN=spec.range_uN, max_rate_hz=spec.max_rate_hz,
                         clock=clock, calibration=calibration)
        self.spec = spec
        self.offset_V = spec.offset_V
        self.sensitivity_uN_per_V = spec.sensitivity_uN_per_V
        module = module or _import_nidaqmx()
        if module is None:
            raise DeviceError(f"{spec.name}: {INSTALL}")
        self._errors = module.errors.Error
        self._task = None
        try:
            self._task = module.Task()
            self._task.ai_channels.add_ai_voltage_chan(spec.physical_channel, min_val=VOLTS[0], max_val=VOLTS[1])
        except self._errors as exc:
            self.close()
            raise DeviceError(f"{spec.name}: NI-DAQmx cannot open {spec.physical_channel} ({_first_line(exc)}): "
                              "check the device's name in NI MAX and that the channel is an analog input") from None

    def volts(self) -> float:
        try:
            value = self._task.read()
        except self._errors as exc:
            raise DeviceError(f"{self.name}: NI-DAQmx could not read {self.spec.physical_channel} "
                              f"({_first_line(exc)}): check the device in NI MAX") from None
        if isinstance(value, (list, tuple)):
            value = value[0]
        return float(value)

    def _read_raw_uN(self) -> float:
        volts = self.volts()
        raw = (volts - self.offset_V) * self.sensitivity_uN_per_V
        if abs(volts) >= RAIL_FRACTION * VOLTS[1]:  # the input clipped: whatever it reads is saturated
            return raw if abs(raw) >= self.range_uN else (self.range_uN if raw >= 0 else -self.range_uN)
        return raw

    def _tare(self) -> None:
        readings = [self.volts() for _ in range(TARE_READS)]
        self.offset_V = sum(readings) / len(readings)

    def describe(self) -> str:
        return (super().describe() + f" (NI-DAQmx {self.spec.physical_channel}, {self.sensitivity_uN_per_V:g} µN/V, "
                f"offset {self.offset_V:.4f} V)")

    def close(self) -> None:
        if self._task is not None:
            try:
                self._task.close()
            except self._errors:
                pass
            self._task = None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
