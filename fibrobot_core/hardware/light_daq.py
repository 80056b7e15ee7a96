"""A light on an analog output of an NI DAQ (``driver = "nidaqmx"``): the
output drives the LED driver's modulation input, percent to volts linearly
from ``min_volts`` (0 %) to ``max_volts`` (100 %).

Through NI's ``nidaqmx`` package (the optional ``daq`` extra: ``pip install
'fibrobot[daq]'``, and NI-DAQmx itself), imported only when such a light is
opened; :func:`nidaqmx_status` says in one line what is missing.  The calls
are those of NI's own examples (``nidaqmx.Task()``,
``task.ao_channels.add_ao_voltage_chan(physical_channel, min_val=,
max_val=)``, ``task.write(volts)``, ``task.close()``; errors derive from
``nidaqmx.errors.Error``).  An analog output cannot be read back.
"""

from __future__ import annotations

from fibrobot_core.errors import DeviceError
from fibrobot_core.hardware.lights import Light
from fibrobot_core.hardware.profile_lights import NidaqLightSpec

INSTALL = "NI-DAQmx lights need the optional 'nidaqmx' package: pip install 'fibrobot[daq]' (and NI-DAQmx from NI)"


def _import_nidaqmx():
    try:
        import nidaqmx
    except ImportError:
        return None
    return nidaqmx


def nidaqmx_status(module=None) -> str | None:
    """None when NI-DAQmx lights can be opened, else why not (one line)."""
    module = module or _import_nidaqmx()
    if module is None:
        return INSTALL
    return None


class NidaqLight(Light):
    """An analog output of an NI DAQ; ``module`` is ``nidaqmx`` or an object of its shape (the
    simulated DAQ)."""

    driver = "nidaqmx"

    def __init__(self, spec: NidaqLightSpec, module=None):
        super().__init__(spec.name)
        self.spec = spec
        module = module or _import_nidaqmx()
        if module is None:
            raise DeviceError(f"{spec.name}: {INSTALL}")
        self._errors = module.errors.Error
        self._task = None
        try:
            self._task = module.Task()
            self._task.ao_channels.add_ao_voltage_chan(spec.physical_channel, min_val=spec.min_volts,
                                                       max_val=spec.max_volts)
        except self._errors as exc:
            self.close()
            raise DeviceError(f"{spec.name}: NI-DAQmx cannot open {spec.physical_channel} ({_first_line(exc)}): "
                              "check the device's name in NI MAX and the channel, and min_volts/max_volts "
                              "against its output range") from None
        self.volts = None  # the last output written

    def volts_of(self, percent: float) -> float:
        return self.spec.min_volts + (self.spec.max_volts - self.spec.min_volts) * percent / 100.0

    def _do_set(self, percent: float) -> None:
        volts = self.volts_of(percent)
        try:
            self._task.write(volts)
        except self._errors as exc:
            raise DeviceError(f"{self.name}: NI-DAQmx could not write {volts:.3f} V to {self.spec.physical_channel} "
                              f"({_first_line(exc)}): check the device in NI MAX") from None
        self.volts = volts

    def describe(self) -> str:
        volts = "nothing written" if self.volts is None else f"{self.volts:.3f} V"
        return (f"{self.name}: nidaqmx {self.spec.physical_channel}: {self.intensity_percent:g} % ({volts}; an analog "
                "output, no read-back)")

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
