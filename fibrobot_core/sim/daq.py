"""A simulated NI DAQ behind an object of the ``nidaqmx`` package's shape
(``Task()``, ``task.ao_channels.add_ao_voltage_chan(...)``, ``task.write``,
``task.close``, ``errors.Error`` / ``errors.DaqError``), so that the real
NI-DAQmx light driver runs against it.

The device (``sim``) has the analog outputs ``ao0`` .. ``ao3``, ±10 V (another
range can be given, as NI's USB-6008 has 0 .. 5 V); what
each holds is the volts last written.  The LED drivers behind them take a
0 .. 5 V modulation input (full light at 5 V and above, as Thorlabs' LEDD1B's
modulation input: assumed), so what light an output gives is the device's
own physics, whatever the profile's volts say.  The error codes are
NI-DAQmx's for a channel that does not exist (-200170, as NI's examples and
public fakes use it) and, assumed, for an unsupported range (-200077).
"""

from __future__ import annotations

import threading
from types import SimpleNamespace

OUTPUT_RANGE_V = (-10.0, 10.0)
LED_FULL_SCALE_V = 5.0
NO_SUCH_CHANNEL = -200170
UNSUPPORTED_VALUE = -200077


class Error(Exception):
    """As ``nidaqmx.errors.Error``: the base of the package's errors."""


class DaqError(Error):
    def __init__(self, message: str, error_code: int, task_name: str = ""):
        super().__init__(f"{message}\nStatus Code: {error_code}")
        self.error_code = error_code


class SimulatedDaq:
    """The ``nidaqmx``-shaped module of one simulated device named ``device``."""

    def __init__(self, device: str = "sim", outputs: int = 4, output_range_v: tuple[float, float] = OUTPUT_RANGE_V):
        self.device = device
        self.output_range_v = output_range_v
        self.errors = SimpleNamespace(Error=Error, DaqError=DaqError)
        self.DaqError = DaqError
        self.volts = {f"{device}/ao{k}": 0.0 for k in range(outputs)}
        self.writes: list[tuple[str, float]] = []  # (physical channel, volts) in order
        self._lock = threading.Lock()

    def Task(self) -> _Task:  # noqa: N802 (nidaqmx's name)
        return _Task(self)

    def output_fraction(self, physical_channel: str) -> float:
        """The share of full light the LED driver on ``physical_channel`` gives now."""
        volts = self.volts.get(physical_channel, 0.0)
        return min(max(volts / LED_FULL_SCALE_V, 0.0), 1.0)


class _Task:
    def __init__(self, daq: SimulatedDaq):
        self._daq = daq
        self.channels: list[tuple[str, float, float]] = []
        self.closed = False
        self.ao_channels = SimpleNamespace(add_ao_voltage_chan=self._add_ao_voltage_chan)

    def _add_ao_voltage_chan(self, physical_channel: str, name_to_assign_to_channel: str = "",
                             min_val: float = -10.0, max_val: float = 10.0, **_units) -> None:
        if physical_channel not in self._daq.volts:
            raise DaqError(f"Physical channel specified does not exist on this device.\nChannel Name: "
                           f"{physical_channel}", NO_SUCH_CHANNEL)
        lo, hi = self._daq.output_range_v
        if not lo <= min_val < max_val <= hi:
            raise DaqError(f"Requested value is not a supported value for this property.\nRange: {min_val} .. "
                           f"{max_val} V", UNSUPPORTED_VALUE)
        self.channels.append((physical_channel, float(min_val), float(max_val)))

    def write(self, data, auto_start=True, timeout=10.0) -> int:
        if self.closed:
            raise DaqError("The task has been closed.", -200088)
        values = list(data) if isinstance(data, (list, tuple)) else [data]
        if len(values) != len(self.channels):
            raise DaqError(f"Write: {len(values)} values for {len(self.channels)} channels", UNSUPPORTED_VALUE)
        for (_channel, lo, hi), value in zip(self.channels, values):
            if not lo <= float(value) <= hi:
                raise DaqError(f"Requested value {value} V is outside the channel's range {lo} .. {hi} V",
                               UNSUPPORTED_VALUE)
        with self._daq._lock:
            for (channel, _lo, _hi), value in zip(self.channels, values):
                self._daq.volts[channel] = float(value)
                self._daq.writes.append((channel, float(value)))
        return 1

    def close(self) -> None:
        self.closed = True
