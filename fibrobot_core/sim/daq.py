"""A simulated NI DAQ behind an object of the ``nidaqmx`` package's shape
(``Task()``, ``task.ao_channels.add_ao_voltage_chan(...)``, ``task.write``,
``task.ai_channels.add_ai_voltage_chan(...)``, ``task.read``,
``task.close``, ``errors.Error`` / ``errors.DaqError``), so that the real
NI-DAQmx light and force sensor drivers run against it.

The device (``sim``) has the analog outputs ``ao0`` .. ``ao3``, ±10 V (another
range can be given, as NI's USB-6008 has 0 .. 5 V); what
each holds is the volts last written.  The LED drivers behind them take a
0 .. 5 V modulation input (full light at 5 V and above, as Thorlabs' LEDD1B's
modulation input: assumed), so what light an output gives is the device's
own physics, whatever the profile's volts say.  The error codes are
NI-DAQmx's for a channel that does not exist (-200170, as NI's examples and
public fakes use it) and, assumed, for an unsupported range (-200077).

The analog inputs ``ai0`` .. ``ai3`` (±10 V) read 0 V unless a transducer is attached
(:meth:`SimulatedDaq.attach`): a force sensor's amplifier, whose output is ``load /
sensitivity + offset + drift + noise`` volts (:class:`SimForceTransducer`), clipped at the
channel's range as an input clips.
"""

from __future__ import annotations

import random
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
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


INPUT_RANGE_V = (-10.0, 10.0)


def _no_load() -> float:
    return 0.0


@dataclass
class SimForceTransducer:
    """A force sensor's amplifier on an analog input: ``load_uN() / sensitivity_uN_per_V + offset_V +
    drift_V_per_s * (t - t0_s) + N(0, noise_V)`` volts, ``t`` on the DAQ's clock."""

    load_uN: Callable[[], float] = _no_load
    sensitivity_uN_per_V: float = 1000.0
    offset_V: float = 0.0
    noise_V: float = 0.0
    drift_V_per_s: float = 0.0
    t0_s: float = 0.0
    seed: int = 0
    _rng: random.Random = field(init=False, repr=False)

    def __post_init__(self):
        self._rng = random.Random(self.seed)

    def volts(self, now_s: float) -> float:
        noise = self._rng.gauss(0.0, self.noise_V) if self.noise_V > 0 else 0.0
        return (float(self.load_uN()) / self.sensitivity_uN_per_V + self.offset_V
                + self.drift_V_per_s * (now_s - self.t0_s) + noise)


class SimulatedDaq:
    """The ``nidaqmx``-shaped module of one simulated device named ``device`` (``clock``: what the
    inputs' drift runs on; None: no time passes)."""

    def __init__(self, device: str = "sim", outputs: int = 4, output_range_v: tuple[float, float] = OUTPUT_RANGE_V,
                 inputs: int = 4, clock=None):
        self.device = device
        self.output_range_v = output_range_v
        self.clock = clock
        self.errors = SimpleNamespace(Error=Error, DaqError=DaqError)
        self.DaqError = DaqError
        self.volts = {f"{device}/ao{k}": 0.0 for k in range(outputs)}
        self.inputs: dict[str, SimForceTransducer | None] = {f"{device}/ai{k}": None for k in range(inputs)}
        self.writes: list[tuple[str, float]] = []  # (physical channel, volts) in order
        self.reads = 0  # analog input samples taken
        self._lock = threading.Lock()

    def attach(self, physical_channel: str, transducer: SimForceTransducer) -> SimForceTransducer:
        """Wire ``transducer`` to the analog input ``physical_channel`` ("sim/ai0")."""
        if physical_channel not in self.inputs:
            raise ValueError(f"the simulated DAQ has the analog inputs {', '.join(self.inputs)}, not "
                             f"{physical_channel!r}")
        self.inputs[physical_channel] = transducer
        return transducer

    def input_volts(self, physical_channel: str) -> float:
        """What the input sees now (before the channel's range clips it)."""
        transducer = self.inputs.get(physical_channel)
        now = self.clock.now() if self.clock is not None else 0.0
        return 0.0 if transducer is None else transducer.volts(now)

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
        self.ai_channels = SimpleNamespace(add_ai_voltage_chan=self._add_ai_voltage_chan)
        self.inputs: list[tuple[str, float, float]] = []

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

    def _add_ai_voltage_chan(self, physical_channel: str, name_to_assign_to_channel: str = "",
                             terminal_config=None, min_val: float = -5.0, max_val: float = 5.0, **_units) -> None:
        if physical_channel not in self._daq.inputs:
            raise DaqError(f"Physical channel specified does not exist on this device.\nChannel Name: "
                           f"{physical_channel}", NO_SUCH_CHANNEL)
        lo, hi = INPUT_RANGE_V
        if not lo <= min_val < max_val <= hi:
            raise DaqError(f"Requested value is not a supported value for this property.\nRange: {min_val} .. "
                           f"{max_val} V", UNSUPPORTED_VALUE)
        self.inputs.append((physical_channel, float(min_val), float(max_val)))

    def read(self, number_of_samples_per_channel=None, timeout=10.0):
        """As nidaqmx's on-demand read: one channel, one sample -> a float; ``number_of_samples_per_channel``
        -> a list (several channels: a list per channel)."""
        if self.closed:
            raise DaqError("The task has been closed.", -200088)
        if not self.inputs:
            raise DaqError("Read: the task has no analog input channels", UNSUPPORTED_VALUE)
        n = 1 if number_of_samples_per_channel is None else int(number_of_samples_per_channel)
        data = []
        with self._daq._lock:
            for channel, lo, hi in self.inputs:
                data.append([min(max(self._daq.input_volts(channel), lo), hi) for _ in range(n)])
                self._daq.reads += n
        if number_of_samples_per_channel is None:
            return data[0][0] if len(data) == 1 else [d[0] for d in data]
        return data[0] if len(data) == 1 else data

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
